//! The kiosk's plain logic, apart from the window and the GPU: the
//! adaptive quality controller, the heads-up line and its bitmap font, the
//! screen layout and the slice images, the input sources and their
//! fail-over, the view the commands move, the mouse pick, key chords, the
//! controls (undo, presets, lens size, saved states, the dead man's
//! switch), the feedback drawn over the 3D view, and the log. Imports nothing from `gpu` or
//! `render`; `loupe kiosk` (tools) puts it on the screen.

pub mod chord;
pub mod controller;
pub mod controls;
pub mod feedback;
pub mod hud;
pub mod input;
pub mod layout;
pub mod log;
pub mod pick;
pub mod slices;
pub mod view;

pub use chord::{Chord, Modifiers};
pub use controller::{Controller, ControllerConfig, Level};
pub use hud::{HudState, Mode, PixelOrder};
pub use input::{Active, Failover, InputSpec};
pub use layout::{layout, layout_lines, Arrangement, Layout, WindowRect};
pub use log::{FrameTimes, KioskLog, Percentiles};
pub use slices::Plane;
pub use view::ViewState;
