//! The heads-up line at the bottom of the screen: mode, tracking state,
//! input source, frame time, quality level, the procedure's stage and what
//! a control just did, drawn with the 8×8 bitmap font of the `font8x8`
//! crate into a strip of 32-bit pixels on the CPU (the presenter copies
//! the strip onto the swapchain image). It fits any width: long words,
//! else short ones, else as many lines as it takes; never cut off.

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
    /// The procedure's stage (the saved state edits go to), if the scene lists stages.
    pub stage: Option<String>,
    /// What a control just did ("undo: 1200 vertices"), for a few seconds.
    pub message: Option<String>,
}

const WHITE: [u8; 3] = [235, 235, 235];
const RED: [u8; 3] = [255, 70, 60];
const CYAN: [u8; 3] = [110, 220, 255];
const YELLOW: [u8; 3] = [255, 210, 0];

/// One field of the line: its long and short words, and its colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub long: String,
    pub short: String,
    pub rgb: [u8; 3],
}

/// The tracking field in fewer letters.
fn short_tracking(t: &str) -> String {
    let t = t.replace(", mouse", "+mouse");
    [
        ("waiting for camera", "no cam"),
        ("TRACKING LOST", "LOST"),
        ("CAMERA DISCONNECTED", "NO CAM"),
        ("script ended", "ended"),
        ("tracked", "ok"),
    ]
    .iter()
    .fold(t, |t, (long, short)| t.replace(long, short))
}

/// The input source without its kind or folders.
fn short_input(i: &str) -> String {
    let rest = i.split_once(':').map_or(i, |(_, r)| r);
    rest.rsplit('/').next().unwrap_or(rest).to_string()
}

impl HudState {
    /// The line's text, in the fields' order.
    pub fn text(&self) -> Vec<(String, [u8; 3])> {
        self.fields().into_iter().map(|f| (f.long, f.rgb)).collect()
    }

    /// Every field, long and short.
    pub fn fields(&self) -> Vec<Field> {
        let f = |long: String, short: String, rgb| Field { long, short, rgb };
        let (quality, q) = if self.level == 0 {
            ("quality full".to_string(), "full".to_string())
        } else {
            let n = self.levels.saturating_sub(1);
            (
                format!("quality {}/{n} ({:.0}% res, step x{:.1})", self.level, self.scale * 100.0, self.step_factor),
                format!("q{}/{n}", self.level),
            )
        };
        let mut out = vec![
            f(self.mode.name().to_string(), self.mode.name().to_string(), CYAN),
            f(self.tracking.clone(), short_tracking(&self.tracking), if self.warning { RED } else { WHITE }),
            f(self.input.clone(), short_input(&self.input), WHITE),
            f(format!("{:.1} ms", self.frame_ms), format!("{:.0}ms", self.frame_ms), WHITE),
            f(quality, q, WHITE),
        ];
        if let Some(s) = &self.stage {
            out.push(f(format!("state {s}"), s.clone(), WHITE));
        }
        if let Some(m) = &self.message {
            out.push(f(m.clone(), m.clone(), YELLOW));
        }
        out
    }
}

const SEPARATOR: &str = " | ";

/// The lines the HUD draws across `width` pixels for a window `height`
/// tall: all long words on one line if they fit, else all short words,
/// else the short words over as many lines as needed, a field split only
/// where it alone is wider than the window.
pub fn fit(state: &HudState, width: u32, height: u32) -> Vec<Vec<(String, [u8; 3])>> {
    let s = glyph_scale(height);
    let cols = (width.saturating_sub(8 * s) / (8 * s)).max(1) as usize;
    let fields = state.fields();
    let one_line = |pick: &dyn Fn(&Field) -> &String| {
        let n: usize = fields.iter().map(|f| pick(f).chars().count()).sum::<usize>()
            + SEPARATOR.len() * fields.len().saturating_sub(1);
        (n <= cols).then(|| fields.iter().map(|f| (pick(f).clone(), f.rgb)).collect::<Vec<_>>())
    };
    if let Some(l) = one_line(&|f| &f.long).or_else(|| one_line(&|f| &f.short)) {
        return vec![l];
    }
    let mut lines: Vec<Vec<(String, [u8; 3])>> = vec![Vec::new()];
    let mut used = 0usize;
    for f in &fields {
        let chars: Vec<char> = f.short.chars().collect();
        for piece in chars.chunks(cols) {
            let piece: String = piece.iter().collect();
            let n = piece.chars().count();
            let sep = if used == 0 { 0 } else { SEPARATOR.len() };
            if used > 0 && used + sep + n > cols {
                lines.push(Vec::new());
                used = 0;
            }
            let sep = if used == 0 { 0 } else { SEPARATOR.len() };
            used += sep + n;
            lines.last_mut().expect("one line at least").push((piece, f.rgb));
        }
    }
    lines
}

/// Height of a one-line HUD strip for a window `height` pixels tall: the
/// glyphs double from 8 to 16 pixels on windows 480 pixels tall and up.
pub fn bar_height(height: u32) -> u32 {
    bar_height_lines(height, 1)
}

/// Height of a strip of `lines` lines.
pub fn bar_height_lines(height: u32, lines: u32) -> u32 {
    let s = glyph_scale(height);
    let lines = lines.max(1);
    (lines * 8 * s + (lines - 1) * 2 * s + 4).min(height)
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

/// Draws the line into `pixels`, the HUD strip (`width` 4-byte pixels a
/// row, as many whole rows as it holds), over a dark background that fills
/// the strip, `n` being how many lines [`fit`] gives; returns `n`. A strip
/// laid out for fewer lines (`bar_height_lines`) shows the first ones only.
pub fn draw(state: &HudState, pixels: &mut [u8], width: u32, window_height: u32, order: PixelOrder) -> u32 {
    let lines = fit(state, width, window_height);
    let h = (pixels.len() / (width as usize * 4).max(1)) as u32;
    let n = (width as usize * h as usize * 4).min(pixels.len());
    for px in pixels[..n].chunks_exact_mut(4) {
        px.copy_from_slice(&[16, 16, 16, 255]);
    }
    let s = glyph_scale(window_height);
    let grey = [120u8, 120, 120];
    for (k, line) in lines.iter().enumerate() {
        let mut x = 4 * s;
        let y0 = 2 + k as u32 * 10 * s;
        for (i, (text, rgb)) in line.iter().enumerate() {
            if i > 0 {
                x = draw_text(pixels, width, h, x, y0, SEPARATOR, grey, s, order);
            }
            x = draw_text(pixels, width, h, x, y0, text, *rgb, s, order);
        }
    }
    lines.len() as u32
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
            stage: None,
            message: None,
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
        let y0 = 2;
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

    /// The columns of text pixels (anything brighter than the background) in each glyph row band.
    fn text_extent(px: &[u8], w: u32, h: u32) -> Option<(u32, u32)> {
        let mut ext: Option<(u32, u32)> = None;
        for y in 0..h {
            for x in 0..w {
                let o = ((y * w + x) * 4) as usize;
                if px[o..o + 3].iter().any(|&c| c > 60) {
                    ext = Some(ext.map_or((x, x), |(a, b)| (a.min(x), b.max(x))));
                }
            }
        }
        ext
    }

    #[test]
    fn the_line_fits_every_width_from_800_to_3840_without_cutting_anything() {
        let busy = HudState {
            tracking: "TRACKING LOST, mouse".into(),
            input: "replay:/srv/recordings/theatre-3/2026-12-16-morning.ldr".into(),
            frame_ms: 1234.56,
            stage: Some("resection".into()),
            message: Some("preset CT-Muscle +150 in the lens".into()),
            ..state()
        };
        for (width, height) in [(800u32, 600u32), (1024, 768), (1280, 720), (1920, 1080), (2560, 1440), (3840, 2160)] {
            let lines = fit(&busy, width, height);
            let cols = ((width - 16) / 16) as usize;
            for line in &lines {
                let n: usize = line.iter().map(|t| t.0.chars().count()).sum::<usize>() + 3 * (line.len() - 1);
                assert!(n <= cols, "{width}: {n} characters on a line of {cols}");
            }
            // Every field is there whole, in its long or its short words.
            let text: String = lines.iter().flatten().map(|t| t.0.as_str()).collect();
            for f in busy.fields() {
                assert!(
                    text.contains(&f.long) || text.contains(&f.short),
                    "{width}: {:?} missing from {text:?}",
                    f.short
                );
            }
            // Drawn: the strip holds every line, and no glyph touches the right edge.
            let h = bar_height_lines(height, lines.len() as u32);
            let mut px = vec![0u8; (width * h * 4) as usize];
            assert_eq!(draw(&busy, &mut px, width, height, PixelOrder::Rgba), lines.len() as u32);
            let (_, right) = text_extent(&px, width, h).expect("text drawn");
            assert!(right < width - 4, "{width}: text reaches column {right}");
            if width >= 3840 {
                assert_eq!(lines.len(), 1, "{width}: one line, long words");
                assert!(text.contains("quality 3/7 (55% res"), "{text}");
            }
        }
        let at_800 = fit(&busy, 800, 600);
        assert!(at_800.len() >= 2, "800 px needs a second line: {at_800:?}");
        // A field wider than the whole line is split, not cut.
        let lines = fit(&busy, 120, 600);
        let text: String = lines.iter().flatten().map(|t| t.0.as_str()).collect();
        assert!(text.contains("2026-12-16-morning.ldr"), "{text}");
    }
}
