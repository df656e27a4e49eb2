//! The heads-up line at the bottom of the screen: mode, tracking state,
//! input source, frame time and quality level, drawn with the 8×8 bitmap
//! font of the `font8x8` crate into a strip of 32-bit pixels on the CPU
//! (the presenter copies the strip onto the swapchain image).

use font8x8::{UnicodeFonts, BASIC_FONTS};

/// The explore / edit mode shown first on the line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Explore,
    Erase,
    Select,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Explore => "EXPLORE",
            Mode::Erase => "ERASE",
            Mode::Select => "SELECT",
        }
    }
}

/// Everything the line says.
#[derive(Clone, Debug, PartialEq)]
pub struct HudState {
    pub mode: Mode,
    /// "tracked", "tracking lost", "camera disconnected", "script ended", "mouse".
    pub tracking: String,
    /// Whether the tracking state is a warning (drawn in red).
    pub warning: bool,
    /// The input source as named on the command line.
    pub input: String,
    pub frame_ms: f64,
    /// Quality level (0 = full) and how many there are.
    pub level: usize,
    pub levels: usize,
    /// Render resolution scale and step factor of that level.
    pub scale: f64,
    pub step_factor: f64,
}

impl HudState {
    /// The line's text, in the fields' order.
    pub fn text(&self) -> Vec<(String, [u8; 3])> {
        const WHITE: [u8; 3] = [235, 235, 235];
        const RED: [u8; 3] = [255, 70, 60];
        const CYAN: [u8; 3] = [110, 220, 255];
        let quality = if self.level == 0 {
            "quality full".to_string()
        } else {
            format!(
                "quality {}/{} ({:.0}% res, step x{:.1})",
                self.level,
                self.levels.saturating_sub(1),
                self.scale * 100.0,
                self.step_factor
            )
        };
        vec![
            (self.mode.name().to_string(), CYAN),
            (self.tracking.clone(), if self.warning { RED } else { WHITE }),
            (self.input.clone(), WHITE),
            (format!("{:.1} ms", self.frame_ms), WHITE),
            (quality, WHITE),
        ]
    }
}

/// Height of the HUD strip for a window `height` pixels tall: the glyphs
/// double from 8 to 16 pixels on windows 480 pixels tall and up.
pub fn bar_height(height: u32) -> u32 {
    (glyph_scale(height) * 8 + 4).min(height)
}

fn glyph_scale(height: u32) -> u32 {
    if height >= 480 {
        2
    } else {
        1
    }
}

/// Byte order of the target pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelOrder {
    Bgra,
    Rgba,
}

/// Draws the line into `pixels`, a `width`×`bar_height(window_height)`
/// strip of 4-byte pixels, over a dark background; text that does not fit
/// is cut at the right edge.
pub fn draw(state: &HudState, pixels: &mut [u8], width: u32, window_height: u32, order: PixelOrder) {
    let h = bar_height(window_height);
    let n = (width as usize * h as usize * 4).min(pixels.len());
    for px in pixels[..n].chunks_exact_mut(4) {
        px.copy_from_slice(&[16, 16, 16, 255]);
    }
    let s = glyph_scale(window_height);
    let mut x = 4 * s;
    let y0 = (h.saturating_sub(8 * s)) / 2;
    let grey = [120u8, 120, 120];
    for (i, (text, rgb)) in state.text().iter().enumerate() {
        if i > 0 {
            x = draw_text(pixels, width, h, x, y0, " | ", grey, s, order);
        }
        x = draw_text(pixels, width, h, x, y0, text, *rgb, s, order);
    }
}

/// Draws `text` at (`x`, `y`) into a `width`×`height` image of 4-byte
/// pixels, glyphs `scale` times 8 pixels; stops at the right edge. Returns
/// the x after the last glyph.
#[allow(clippy::too_many_arguments)]
pub fn draw_text(
    pixels: &mut [u8],
    width: u32,
    height: u32,
    mut x: u32,
    y: u32,
    text: &str,
    [r, g, b]: [u8; 3],
    scale: u32,
    order: PixelOrder,
) -> u32 {
    let s = scale.max(1);
    let colour = match order {
        PixelOrder::Bgra => [b, g, r, 255],
        PixelOrder::Rgba => [r, g, b, 255],
    };
    let n = (width as usize * height as usize * 4).min(pixels.len());
    for ch in text.chars() {
        if x + 8 * s > width {
            return x;
        }
        let glyph = BASIC_FONTS.get(ch).or_else(|| BASIC_FONTS.get('?')).unwrap_or([0; 8]);
        for (gy, row) in glyph.iter().enumerate() {
            for gx in 0..8u32 {
                // font8x8 stores the leftmost pixel in the lowest bit.
                if row >> gx & 1 == 0 {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let (px, py) = (x + gx * s + dx, y + gy as u32 * s + dy);
                        let o = (py as usize * width as usize + px as usize) * 4;
                        if py < height && o + 4 <= n {
                            pixels[o..o + 4].copy_from_slice(&colour);
                        }
                    }
                }
            }
        }
        x += 8 * s;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> HudState {
        HudState {
            mode: Mode::Explore,
            tracking: "tracking lost".into(),
            warning: true,
            input: "synthetic:right-sweep".into(),
            frame_ms: 31.25,
            level: 3,
            levels: 8,
            scale: 0.55,
            step_factor: 1.8,
        }
    }

    #[test]
    fn the_line_names_mode_tracking_input_time_and_quality() {
        let text: Vec<String> = state().text().into_iter().map(|t| t.0).collect();
        assert_eq!(
            text,
            vec!["EXPLORE", "tracking lost", "synthetic:right-sweep", "31.2 ms", "quality 3/7 (55% res, step x1.8)"]
        );
        let full = HudState { level: 0, ..state() };
        assert_eq!(full.text()[4].0, "quality full");
    }

    #[test]
    fn glyphs_land_in_the_strip_in_their_colour() {
        let (w, wh) = (400u32, 120u32);
        let h = bar_height(wh);
        assert_eq!(h, 12);
        let mut px = vec![0u8; (w * h * 4) as usize];
        draw(&state(), &mut px, w, wh, PixelOrder::Rgba);
        let colours: std::collections::HashSet<[u8; 4]> =
            px.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
        assert!(colours.contains(&[16, 16, 16, 255]), "background");
        assert!(colours.contains(&[110, 220, 255, 255]), "the mode in cyan");
        assert!(colours.contains(&[255, 70, 60, 255]), "lost tracking in red");
        // "E" of EXPLORE: its top row (0x7F) lights the first 7 columns of its cell.
        let y0 = (h - 8) / 2;
        let row: Vec<bool> = (4..12).map(|x| px[((y0 * w + x) * 4) as usize] == 110).collect();
        assert_eq!(row, vec![true, true, true, true, true, true, true, false]);
        // BGRA swaps red and blue.
        let mut bgra = vec![0u8; (w * h * 4) as usize];
        draw(&state(), &mut bgra, w, wh, PixelOrder::Bgra);
        let o = ((y0 * w + 4) * 4) as usize;
        assert_eq!(&bgra[o..o + 4], &[255, 220, 110, 255]);
    }

    #[test]
    fn a_narrow_window_cuts_the_line_without_writing_outside() {
        let (w, wh) = (40u32, 100u32);
        let mut px = vec![7u8; (w * bar_height(wh) * 4) as usize + 16];
        draw(&state(), &mut px, w, wh, PixelOrder::Rgba);
        assert!(px[px.len() - 16..].iter().all(|&b| b == 7), "nothing past the strip");
    }
}
