//! 3D Slicer's volume property file (`.vp`), as
//! `vtkMRMLVolumePropertyStorageNode` writes it: nine lines, in this order
//! (diffuse comes before ambient):
//!
//! 1. interpolation type (0 nearest, 1 linear)
//! 2. shade (0 or 1)
//! 3. diffuse, 4. ambient, 5. specular, 6. specular power
//! 7. scalar opacity: a count N, then N numbers, (x, a) pairs
//! 8. gradient opacity: the same (kept, not rendered)
//! 9. colour transfer: a count N, then N numbers, (x, r, g, b) quadruples
//!
//! Errors name the file, the line and the field.

use std::path::Path;

use super::file::FieldError;
use super::presets::Interpolation;
use super::quality::Shading;
use super::transfer::{ColorPoint, OpacityPoint, TransferFunction};

/// What a `.vp` file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeProperty {
    pub tf: TransferFunction,
    /// (gradient magnitude, opacity factor): Slicer's; not rendered by Loupe.
    pub gradient_opacity: Vec<(f64, f64)>,
    pub shade: bool,
    pub shading: Shading,
    pub interpolation: Interpolation,
}

/// The file's fields, line by line.
const FIELDS: [&str; 9] = [
    "interpolation",
    "shade",
    "diffuse",
    "ambient",
    "specular",
    "specularPower",
    "scalarOpacity",
    "gradientOpacity",
    "colorTransfer",
];

/// A `.vp` is nine short lines; a larger file is not one.
const MAX_BYTES: u64 = 1 << 20;

pub fn load_slicer_vp(path: &Path) -> Result<VolumeProperty, FieldError> {
    let text = read_text_file(path, MAX_BYTES, "a readable Slicer volume property file (.vp) under 1 MiB")?;
    parse_slicer_vp(&text, &path.display().to_string())
}

/// Reads a small text file that a scene names (a `.vp`, a colour map)
/// through a limit, so a device or a growing file cannot hold the reader;
/// what goes wrong is a [`FieldError`] on the file's `file` field.
pub(super) fn read_text_file(path: &Path, max: u64, expected: &str) -> Result<String, FieldError> {
    let unreadable = |found: String| FieldError {
        file: path.display().to_string(),
        line: None,
        key: "file".into(),
        expected: expected.into(),
        found,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| std::io::Read::read_to_end(&mut std::io::Read::take(f, max + 1), &mut bytes))
        .map_err(|e| unreadable(e.to_string()))?;
    if bytes.len() as u64 > max {
        return Err(unreadable("a longer file".into()));
    }
    String::from_utf8(bytes).map_err(|_| unreadable("text that is not UTF-8".into()))
}

/// Parses `.vp` text; `name_for_errors` names it in messages.
pub fn parse_slicer_vp(text: &str, name_for_errors: &str) -> Result<VolumeProperty, FieldError> {
    let lines: Vec<&str> = text.lines().collect();
    let err = |i: usize, expected: &str, found: &str| FieldError {
        file: name_for_errors.to_string(),
        line: Some(i + 1),
        key: FIELDS[i].to_string(),
        expected: expected.to_string(),
        found: if found.chars().count() > 60 {
            format!("{}…", found.chars().take(60).collect::<String>())
        } else {
            found.into()
        },
    };
    let line = |i: usize| -> Result<&str, FieldError> {
        match lines.get(i).map(|l| l.trim()) {
            Some(l) if !l.is_empty() => Ok(l),
            _ => Err(err(i, "a value on this line (a .vp file has 9 lines)", "nothing")),
        }
    };
    let flag = |i: usize| -> Result<bool, FieldError> {
        match line(i)? {
            "0" => Ok(false),
            "1" => Ok(true),
            other => Err(err(i, "0 or 1", other)),
        }
    };
    let coeff = |i: usize, max: f64| -> Result<f64, FieldError> {
        let l = line(i)?;
        l.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && (0.0..=max).contains(x))
            .ok_or_else(|| err(i, &format!("a number in [0, {max}]"), l))
    };
    let interpolation = if flag(0)? { Interpolation::Linear } else { Interpolation::Nearest };
    let shade = flag(1)?;
    let shading = Shading {
        diffuse: coeff(2, 1.0)?,
        ambient: coeff(3, 1.0)?,
        specular: coeff(4, 1.0)?,
        shininess: coeff(5, f64::MAX)?,
    };
    let series = |i: usize, group: usize| -> Result<Vec<Vec<f64>>, FieldError> {
        let l = line(i)?;
        let expected = format!("a count N (a multiple of {group}, at least {group}) and then N finite numbers");
        let numbers: Vec<f64> = l
            .split_whitespace()
            .map(|w| w.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()
            .ok_or_else(|| err(i, &expected, l))?;
        let (count, values) = numbers.split_first().ok_or_else(|| err(i, &expected, l))?;
        if *count < group as f64
            || count.fract() != 0.0
            || !(*count as usize).is_multiple_of(group)
            || *count as usize != values.len()
        {
            return Err(err(i, &expected, l));
        }
        Ok(values.chunks(group).map(<[f64]>::to_vec).collect())
    };
    let in01 = |v: &f64| (0.0..=1.0).contains(v);
    let mut opacity = Vec::new();
    for p in series(6, 2)? {
        if !in01(&p[1]) {
            return Err(err(6, "opacities in [0, 1]", &format!("{} at {}", p[1], p[0])));
        }
        opacity.push(OpacityPoint { x: p[0], a: p[1] });
    }
    let gradient_opacity = series(7, 2)?.into_iter().map(|p| (p[0], p[1])).collect();
    let mut color = Vec::new();
    for p in series(8, 4)? {
        if !p[1..].iter().all(in01) {
            return Err(err(8, "r, g, b in [0, 1]", &format!("{:?} at {}", &p[1..], p[0])));
        }
        color.push(ColorPoint { x: p[0], rgb: [p[1], p[2], p[3]] });
    }
    if let Some(extra) = lines.iter().skip(FIELDS.len()).position(|l| !l.trim().is_empty()) {
        return Err(FieldError {
            file: name_for_errors.to_string(),
            line: Some(FIELDS.len() + extra + 1),
            key: "end of file".into(),
            expected: "nothing after colorTransfer (line 9)".into(),
            found: lines[FIELDS.len() + extra].chars().take(40).collect(),
        });
    }
    let tf = TransferFunction::new(color, opacity).map_err(|m| err(8, "a valid transfer function", &m))?;
    Ok(VolumeProperty { tf, gradient_opacity, shade, shading, interpolation })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slicer's own test file (Modules/Loadable/VolumeRendering/Testing/Data/Input/VolumeProperty.vp).
    const SLICER_TEST_VP: &str = "1\n1\n0.42\n0.44\n0.46\n38.5\n8 -17 0 13 0 103 1 235 1\n4 -17 1 235 1\n28 -17 1 0 \
                                  0.498039215686275 13 1 0.333333333333333 1 35.5882339477539 1 0.333333333333333 \
                                  0.498039215686275 58.1764717102051 1 0.333333333333333 1 80.7647094726563 1 1 \
                                  0.498039215686275 103 0.333333333333333 0.666666666666667 1 235 1 1 1\n";

    #[test]
    fn slicers_test_file_reads_in_its_field_order() {
        let vp = parse_slicer_vp(SLICER_TEST_VP, "VolumeProperty.vp").unwrap();
        assert_eq!(vp.interpolation, Interpolation::Linear);
        assert!(vp.shade);
        // Line 3 is diffuse, line 4 ambient.
        assert_eq!(vp.shading, Shading { diffuse: 0.42, ambient: 0.44, specular: 0.46, shininess: 38.5 });
        assert_eq!(
            vp.tf.opacity,
            [(-17.0, 0.0), (13.0, 0.0), (103.0, 1.0), (235.0, 1.0)].map(|(x, a)| OpacityPoint { x, a })
        );
        assert_eq!(vp.gradient_opacity, [(-17.0, 1.0), (235.0, 1.0)]);
        assert_eq!(vp.tf.color.len(), 7);
        assert_eq!(vp.tf.color[0], ColorPoint { x: -17.0, rgb: [1.0, 0.0, 0.498039215686275] });
        assert_eq!(vp.tf.color[6], ColorPoint { x: 235.0, rgb: [1.0, 1.0, 1.0] });
        assert_eq!(vp.tf.eval(58.0)[3], 0.5);
    }

    #[test]
    fn bad_files_name_the_file_line_and_field() {
        let lines: Vec<&str> = SLICER_TEST_VP.lines().collect();
        let with = |i: usize, text: &str| {
            let mut l = lines.clone();
            l[i] = text;
            l.join("\n")
        };
        let cases = [
            (with(0, "2"), "bad.vp:1: interpolation: expected 0 or 1, found 2"),
            (with(1, "yes"), "bad.vp:2: shade: expected 0 or 1"),
            (with(2, "1.5"), "bad.vp:3: diffuse: expected a number in [0, 1], found 1.5"),
            (with(3, "-0.1"), "bad.vp:4: ambient: expected a number in [0, 1]"),
            (with(5, "NaN"), "bad.vp:6: specularPower: expected a number in [0, "),
            (with(6, "8 -17 0 13 0 103 1"), "bad.vp:7: scalarOpacity: expected a count N (a multiple of 2"),
            (with(6, "3 -17 0 13"), "bad.vp:7: scalarOpacity: expected a count N"),
            (with(6, "4 0 0 100 2"), "bad.vp:7: scalarOpacity: expected opacities in [0, 1], found 2 at 100"),
            (with(7, "4 -17 x 235 1"), "bad.vp:8: gradientOpacity: expected a count N"),
            (with(8, "5 0 1 1 1 2"), "bad.vp:9: colorTransfer: expected a count N (a multiple of 4"),
            (with(8, "4 0 1 1 2"), "bad.vp:9: colorTransfer: expected r, g, b in [0, 1]"),
            (lines[..5].join("\n"), "bad.vp:6: specularPower: expected a value on this line"),
            (format!("{SLICER_TEST_VP}\nextra"), "bad.vp:11: end of file: expected nothing after colorTransfer"),
        ];
        for (text, want) in cases {
            let e = parse_slicer_vp(&text, "bad.vp").unwrap_err().to_string();
            assert!(e.contains(want), "{e:?} lacks {want:?}");
        }
        let e = load_slicer_vp(Path::new("/nonexistent/x.vp")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/x.vp: file: expected a readable Slicer volume property file"), "{e}");
    }
}
