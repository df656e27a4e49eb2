//! The double-precision CPU reference raycaster: the accuracy oracle.
