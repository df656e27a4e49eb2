//! Input: turns tracked poses (gestures) and mouse events into one stream
//! of `Command`s for the renderer, with One Euro smoothing and an
//! interaction box with hysteresis. Plain logic: it imports nothing from
//! `gpu` or `render`, only poses from `kinect` and the camera from `scene`.

pub mod command;
pub mod engage;
pub mod gesture;
pub mod mouse;
pub mod one_euro;

pub use command::Command;
pub use engage::{Engagement, InteractionSpace};
pub use gesture::{hand_angles, GestureConfig, GestureMapper, GestureView, HandPose, RightHand};
pub use mouse::{LensAxis, MouseButton, MouseConfig, MouseEvent, MouseMapper, Pick};
pub use one_euro::{OneEuro, OneEuro3, OneEuroConfig};
