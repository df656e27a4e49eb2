//! Shared helpers for the end-to-end tests: a validated GPU context that
//! fails the test on any validation message, and small synthetic volumes.

use std::sync::{Arc, Mutex};

use loupe_engine::gpu::{Context, ContextOptions};
use loupe_engine::volume::{Volume, Voxels};

/// A context with the validation layer (and synchronization validation) on.
pub struct Validated {
    pub ctx: Option<Context>,
    store: Arc<Mutex<Vec<String>>>,
}

impl Validated {
    pub fn new() -> Self {
        let opts = ContextOptions { validation: true, ..ContextOptions::from_env() };
        let ctx = Context::new(&opts).expect("a Vulkan 1.3 device with the validation layer");
        let store = ctx.message_store();
        Validated { ctx: Some(ctx), store }
    }

    pub fn ctx(&self) -> &Context {
        self.ctx.as_ref().expect("context alive")
    }

    /// Shuts the device down and fails on any validation message, including
    /// objects the layer reports as leaked at vkDestroyDevice.
    pub fn finish(mut self) {
        drop(self.ctx.take());
        let msgs = self.store.lock().map(|m| m.clone()).unwrap_or_default();
        assert!(msgs.is_empty(), "validation messages:\n{}", msgs.join("\n"));
    }
}

impl Default for Validated {
    fn default() -> Self {
        Self::new()
    }
}

/// A u8 ball of value 200 in a cube of `n` voxels with the given spacing,
/// centred at the origin.
pub fn ball(n: u32, spacing: [f64; 3], radius_mm: f64) -> Volume {
    let mut v = vec![0u8; (n * n * n) as usize];
    let c = (n as f64 - 1.0) * 0.5;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = [(i as f64 - c) * spacing[0], (j as f64 - c) * spacing[1], (k as f64 - c) * spacing[2]];
                if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() <= radius_mm {
                    v[(i + n * (j + n * k)) as usize] = 200;
                }
            }
        }
    }
    let origin = [-c * spacing[0], -c * spacing[1], -c * spacing[2]];
    let mut vol = Volume::axis_aligned([n, n, n], spacing, origin, Voxels::U8(v));
    vol.source = "ball".into();
    vol
}

/// The volume's domain box in index space, as an outward closed mesh.
pub fn box_mesh(v: &Volume) -> (Vec<[f32; 3]>, Vec<u32>) {
    let lo = -0.5f32;
    let [x, y, z] = v.dims.map(|d| d as f32 - 0.5);
    let p = (0..8)
        .map(|c| [if c & 1 == 0 { lo } else { x }, if c & 2 == 0 { lo } else { y }, if c & 4 == 0 { lo } else { z }])
        .collect();
    #[rustfmt::skip]
    let idx = vec![
        0, 2, 1, 1, 2, 3, // -z
        4, 5, 6, 5, 7, 6, // +z
        0, 1, 4, 1, 5, 4, // -y
        2, 6, 3, 3, 6, 7, // +y
        0, 4, 2, 2, 4, 6, // -x
        1, 3, 5, 3, 7, 5, // +x
    ];
    (p, idx)
}
