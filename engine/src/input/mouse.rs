//! The mouse mapping, producing the same commands as the gestures: the
//! lens goes to the depth picked under the cursor (the renderer supplies
//! the pick, from its depth or interval image), the scroll wheel moves it
//! along its axis, its axis follows the surface normal or the view; a left
//! drag rotates; editing is on while the right button is held (the same
//! dead man's switch as the raised left hand).

use glam::DVec3;

use super::command::Command;
use crate::scene::Camera;

/// What the renderer found under the cursor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pick {
    /// Distance along the cursor's ray to the visible surface, mm.
    pub t_mm: f64,
    /// That surface's outward unit normal, when known.
    pub normal: Option<DVec3>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MouseButton {
    Left,
    Right,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MouseEvent {
    /// The cursor moved to pixel (x, y), row 0 at the top; `pick` is `None` over the background.
    Moved {
        x: f64,
        y: f64,
        pick: Option<Pick>,
    },
    /// Wheel lines, positive away from the user (deeper).
    Scrolled {
        lines: f64,
    },
    Button {
        button: MouseButton,
        pressed: bool,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LensAxis {
    /// Into the picked surface (against its normal); the view direction where no normal is known.
    SurfaceNormal,
    /// Along the cursor's ray.
    View,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MouseConfig {
    pub axis: LensAxis,
    pub scroll_mm_per_line: f64,
    pub rotate_deg_per_px: f64,
}

impl Default for MouseConfig {
    fn default() -> Self {
        MouseConfig { axis: LensAxis::SurfaceNormal, scroll_mm_per_line: 5.0, rotate_deg_per_px: 0.4 }
    }
}

/// Turns mouse events over a `width` x `height` view into commands.
pub struct MouseMapper {
    pub config: MouseConfig,
    pub width: u32,
    pub height: u32,
    offset_mm: f64,
    cursor: Option<(f64, f64, Option<Pick>)>,
    drag_from: Option<(f64, f64)>,
    editing: bool,
}

impl MouseMapper {
    pub fn new(config: MouseConfig, width: u32, height: u32) -> Self {
        MouseMapper { config, width, height, offset_mm: 0.0, cursor: None, drag_from: None, editing: false }
    }

    fn lens(&self, camera: &Camera) -> Option<Command> {
        let (x, y, pick) = self.cursor?;
        let pick = pick?;
        let (origin, dir) = camera.ray(x, y, self.width, self.height);
        let axis = match (self.config.axis, pick.normal) {
            (LensAxis::SurfaceNormal, Some(n)) if n.length_squared() > 1e-12 => -n.normalize(),
            _ => dir,
        };
        let surface = origin + dir * pick.t_mm;
        Some(Command::MoveLens { centre: surface + axis * self.offset_mm, axis })
    }

    pub fn handle(&mut self, event: MouseEvent, camera: &Camera) -> Vec<Command> {
        let mut out = Vec::new();
        match event {
            MouseEvent::Moved { x, y, pick } => {
                self.cursor = Some((x, y, pick));
                if let Some((x0, y0)) = self.drag_from {
                    let k = self.config.rotate_deg_per_px;
                    out.push(Command::Rotate { about_up_deg: (x - x0) * k, about_right_deg: (y - y0) * k });
                } else {
                    out.extend(self.lens(camera));
                }
            }
            MouseEvent::Scrolled { lines } => {
                if lines.is_finite() {
                    self.offset_mm += lines * self.config.scroll_mm_per_line;
                    out.extend(self.lens(camera));
                }
            }
            MouseEvent::Button { button: MouseButton::Left, pressed } => match (pressed, self.drag_from) {
                (true, None) => {
                    if let Some((x, y, _)) = self.cursor {
                        self.drag_from = Some((x, y));
                        out.push(Command::RotateBegin);
                    }
                }
                (false, Some(_)) => {
                    self.drag_from = None;
                    out.push(Command::RotateEnd);
                }
                _ => {}
            },
            MouseEvent::Button { button: MouseButton::Right, pressed } => {
                if self.editing != pressed {
                    self.editing = pressed;
                    out.push(Command::SetEditing(pressed));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera::looking_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 500.0, 30.0)
    }

    #[test]
    fn lens_sits_at_the_pick_and_scroll_moves_it_along_its_axis() {
        let cam = camera();
        let mut m = MouseMapper::new(MouseConfig::default(), 64, 64);
        let pick = Pick { t_mm: 480.0, normal: Some(DVec3::Z) };
        let c = m.handle(MouseEvent::Moved { x: 31.5, y: 31.5, pick: Some(pick) }, &cam);
        let Command::MoveLens { centre, axis } = c[0] else { panic!("{c:?}") };
        assert!((centre - DVec3::new(0.0, 0.0, 20.0)).length() < 1e-9, "{centre}");
        assert!((axis - DVec3::NEG_Z).length() < 1e-12, "into the surface");
        let c = m.handle(MouseEvent::Scrolled { lines: 2.0 }, &cam);
        let Command::MoveLens { centre, .. } = c[0] else { panic!("{c:?}") };
        assert!((centre - DVec3::new(0.0, 0.0, 10.0)).length() < 1e-9, "10 mm deeper: {centre}");
        // Over the background there is nothing to put the lens on.
        assert!(m.handle(MouseEvent::Moved { x: 0.0, y: 0.0, pick: None }, &cam).is_empty());
        // A tilted normal orients the lens with the surface, the view axis ignores it.
        let n = DVec3::new(1.0, 0.0, 1.0).normalize();
        let tilted = Some(Pick { t_mm: 480.0, normal: Some(n) });
        let c = m.handle(MouseEvent::Moved { x: 31.5, y: 31.5, pick: tilted }, &cam);
        assert!(matches!(c[0], Command::MoveLens { axis, .. } if (axis + n).length() < 1e-12));
        m.config.axis = LensAxis::View;
        let c = m.handle(MouseEvent::Moved { x: 31.5, y: 31.5, pick: tilted }, &cam);
        assert!(matches!(c[0], Command::MoveLens { axis, .. } if (axis - DVec3::NEG_Z).length() < 1e-12));
    }

    #[test]
    fn drag_rotates_and_editing_lasts_while_the_right_button_is_held() {
        let cam = camera();
        let mut m = MouseMapper::new(MouseConfig::default(), 64, 64);
        m.handle(MouseEvent::Moved { x: 10.0, y: 10.0, pick: None }, &cam);
        assert_eq!(
            m.handle(MouseEvent::Button { button: MouseButton::Left, pressed: true }, &cam),
            vec![Command::RotateBegin]
        );
        let c = m.handle(MouseEvent::Moved { x: 35.0, y: 5.0, pick: None }, &cam);
        assert_eq!(c, vec![Command::Rotate { about_up_deg: 10.0, about_right_deg: -2.0 }]);
        assert_eq!(
            m.handle(MouseEvent::Button { button: MouseButton::Left, pressed: false }, &cam),
            vec![Command::RotateEnd]
        );
        let right = |pressed| MouseEvent::Button { button: MouseButton::Right, pressed };
        assert_eq!(m.handle(right(true), &cam), vec![Command::SetEditing(true)]);
        assert!(m.handle(right(true), &cam).is_empty(), "held: no repeat");
        assert_eq!(m.handle(right(false), &cam), vec![Command::SetEditing(false)]);
    }
}
