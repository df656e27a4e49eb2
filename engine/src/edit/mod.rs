//! Volume editing, the plain-data side: the undo/redo log of brush strokes,
//! the saved editing state (its binary file), keyframes for animation, and
//! the scripted stroke file. The brush itself runs on the GPU (`render`);
//! this module imports nothing from `gpu` or `render`, so all of it is
//! testable without a device.
//!
//! Positions are the deformable meshes' f32 vertex positions exactly as the
//! GPU holds them: undo, redo and saved states restore them bit for bit.

mod footprint;
mod keyframes;
mod state;
mod stroke;
mod undo;

pub use footprint::{Footprint, LayerContents, PixelRect, Redraw, ScreenProjection};
pub use keyframes::{
    interpolate, interpolate_camera, interpolate_positions, Frame, FrameTime, Keyframe, KeyframeError, SelectionFrame,
    Sequence, MAX_FRAMES,
};
pub use state::{
    load_state, mesh_hash, save_state, Deformation, ExpectedSelection, SelectionState, State, StateError, MAGIC,
    VERSION,
};
pub use stroke::{load_strokes, parse_strokes, LensPose, Stroke, StrokeError};
pub use undo::{PushReport, StrokeRecord, UndoError, UndoLog};

/// What a stroke does to its selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EditMode {
    /// The selection is removed from the rendering: rays start behind it.
    Erase,
    /// The selection is shown with its own dataset and transfer function.
    Select,
}

impl EditMode {
    pub fn name(self) -> &'static str {
        match self {
            EditMode::Erase => "erase",
            EditMode::Select => "select",
        }
    }
}

/// How the brush decides that a vertex lies inside the lens.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum InsideTest {
    /// Against the lens's depth image from the pre-pass (the dissertation's test).
    Depth,
    /// Against the lens's primitive or its convex mesh's face planes.
    #[default]
    Analytic,
}

impl InsideTest {
    pub fn name(self) -> &'static str {
        match self {
            InsideTest::Depth => "depth",
            InsideTest::Analytic => "analytic",
        }
    }
}

#[cfg(test)]
mod test_rng {
    /// Test data from the project's one seeded generator.
    pub(crate) use crate::rng::SplitMix64 as Rng;

    /// The vertex data the undo log and state files are tested on.
    pub(crate) trait TestValues {
        /// Any finite f32 bit pattern: subnormals, -0.0 and huge values
        /// included, so exactness is tested on every kind of value.
        fn finite_f32(&mut self) -> f32;

        fn position(&mut self) -> [f32; 3] {
            [self.finite_f32(), self.finite_f32(), self.finite_f32()]
        }

        fn buffer(&mut self, n: usize) -> Vec<[f32; 3]> {
            (0..n).map(|_| self.position()).collect()
        }
    }

    impl TestValues for Rng {
        fn finite_f32(&mut self) -> f32 {
            loop {
                let x = f32::from_bits(self.next_u64() as u32);
                if x.is_finite() {
                    return x;
                }
            }
        }
    }
}
