//! Proxy meshes: marching cubes over a volume, the conservative proxy hull,
//! and OBJ output and input. Plain data; no GPU code here.
