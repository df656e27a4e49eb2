//! The proxy geometry a scene asks for, and a renderer built for a scene.

use crate::gpu::{Context, GpuError};
use crate::mesh::{box_mesh, hull_for_vertex_target, Mesh};
use crate::scene::{Proxy, Scene};

use super::Renderer;

/// The scene's proxy mesh in the volume's index space: the conservative
/// hull of the voxels the transfer function shows, or the bounding box.
/// A transfer function that is opaque everywhere gets the box: every voxel
/// is visible, so there is nothing to skip.
pub fn proxy_mesh(scene: &Scene, progress: &dyn Fn(u64, u64)) -> Mesh {
    match scene.proxy {
        Proxy::Box => box_mesh(&scene.volume),
        Proxy::Hull { vertices } => match scene.tf.transparent_below() {
            Some(iso) if iso.is_finite() => hull_for_vertex_target(&scene.volume, iso, vertices as usize, progress).0,
            Some(_) => box_mesh(&scene.volume),
            // Transparent everywhere: nothing to draw.
            None => Mesh { positions: Vec::new(), indices: Vec::new() },
        },
    }
}

impl Renderer {
    /// Uploads the scene's volume, transfer function and proxy mesh.
    pub fn for_scene(ctx: &Context, scene: &Scene, progress: &dyn Fn(u64, u64)) -> Result<Renderer, GpuError> {
        let mesh = proxy_mesh(scene, progress);
        Renderer::new(ctx, &scene.volume, &scene.tf, &mesh.positions, &mesh.indices, scene.width, scene.height)
    }
}
