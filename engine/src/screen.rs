//! Rectangles of a window, in pixels from its top-left corner: what the
//! presenter composes into (`gpu::present`) and what the kiosk's layout is
//! made of (`kiosk::layout`). Plain data, below both.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WindowRect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl WindowRect {
    pub fn new(x: u32, y: u32, width: u32, height: u32) -> WindowRect {
        WindowRect { x, y, width, height }
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x as f64
            && y >= self.y as f64
            && x < (self.x + self.width) as f64
            && y < (self.y + self.height) as f64
    }
}
