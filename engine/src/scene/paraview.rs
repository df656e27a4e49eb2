//! ParaView colour maps (the JSON its preset manager exports and ships): a
//! list of maps, each with a `Name` and `RGBPoints`, the flat list
//! x, r, g, b, x, r, g, b, …, read as the colour of a transfer function.
//!
//! The x values are taken as written (physical values), or rescaled onto a
//! range the scene gives. Loupe interpolates linearly in RGB between the
//! points; a map whose `ColorSpace` is Diverging, Lab or HSV is read at its
//! points, which for ParaView's dense maps is close. Opacity (`Points`) and
//! indexed (categorical) maps are not read.

use std::path::Path;

use serde_json::Value;

use super::file::FieldError;
use super::slicer_vp::read_text_file;
use super::transfer::ColorPoint;

/// Colour-map files are kilobytes; ParaView's whole preset list is ~1 MiB.
const MAX_BYTES: u64 = 16 << 20;

/// The colour points of the map called `name` (or of the file's only map),
/// x rescaled onto `range` when given.
pub fn load_color_map(
    path: &Path,
    name: Option<&str>,
    range: Option<(f64, f64)>,
) -> Result<Vec<ColorPoint>, FieldError> {
    let text = read_text_file(path, MAX_BYTES, "a readable ParaView colour-map JSON file under 16 MiB")?;
    parse_color_map(&text, &path.display().to_string(), name, range)
}

/// [`load_color_map`] on JSON text; `name_for_errors` names it in messages.
pub fn parse_color_map(
    text: &str,
    name_for_errors: &str,
    name: Option<&str>,
    range: Option<(f64, f64)>,
) -> Result<Vec<ColorPoint>, FieldError> {
    let err = |key: &str, expected: &str, found: String| FieldError {
        file: name_for_errors.to_string(),
        line: None,
        key: key.to_string(),
        expected: expected.to_string(),
        found,
    };
    let json: Value = serde_json::from_str(text).map_err(|e| FieldError {
        file: name_for_errors.to_string(),
        line: Some(e.line()),
        key: "JSON".into(),
        expected: "a ParaView colour map: a list of objects with Name and RGBPoints".into(),
        found: e.to_string(),
    })?;
    let maps: Vec<&Value> = match &json {
        Value::Array(a) => a.iter().collect(),
        v @ Value::Object(_) => vec![v],
        other => return Err(err("JSON", "a list of colour maps or one map object", short(other))),
    };
    let map_name = |m: &Value| m.get("Name").and_then(Value::as_str).unwrap_or("").to_string();
    let names: Vec<String> = maps.iter().map(|m| map_name(m)).collect();
    let (index, map) = match name {
        Some(n) => maps
            .iter()
            .enumerate()
            .find(|(_, m)| map_name(m) == n)
            .ok_or_else(|| err("Name", &format!("a map called {n:?}"), format!("the maps {names:?}")))?,
        None if maps.len() == 1 => (0, &maps[0]),
        None => {
            return Err(err(
                "Name",
                "one map, or color_map_name naming one of them",
                format!("{} maps: {names:?}", maps.len()),
            ))
        }
    };
    let key = format!("[{index}].RGBPoints");
    let expected = "x, r, g, b, … (a multiple of 4 finite numbers, r, g, b in [0, 1])";
    let Some(Value::Array(flat)) = map.get("RGBPoints") else {
        let found = map.get("IndexedColors").map_or("no RGBPoints".to_string(), |_| "an indexed map".into());
        return Err(err(&key, expected, found));
    };
    let numbers: Vec<f64> = flat
        .iter()
        .map(|v| v.as_f64().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| err(&key, expected, short(&Value::Array(flat.clone()))))?;
    if numbers.is_empty() || !numbers.len().is_multiple_of(4) {
        return Err(err(&key, expected, format!("{} numbers", numbers.len())));
    }
    let mut points = Vec::with_capacity(numbers.len() / 4);
    for (i, p) in numbers.chunks(4).enumerate() {
        if !p[1..].iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(err(&format!("{key}[{i}]"), "r, g, b in [0, 1]", format!("{p:?}")));
        }
        points.push(ColorPoint { x: p[0], rgb: [p[1], p[2], p[3]] });
    }
    if let Some((lo, hi)) = range {
        let (a, b) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.x), b.max(p.x)));
        let scale = if b > a { (hi - lo) / (b - a) } else { 0.0 };
        for p in &mut points {
            p.x = lo + (p.x - a) * scale;
        }
    }
    Ok(points)
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// As ParaView exports it (its "Cool to Warm" preset).
    const COOL_TO_WARM: &str = r#"[
  {
    "ColorSpace" : "Diverging",
    "Creator" : "Paraview",
    "Name" : "Cool to Warm",
    "NanColor" : [1, 1, 0],
    "RGBPoints" : [0, 0.23137254902, 0.298039215686, 0.752941176471,
                   0.5, 0.865, 0.865, 0.865,
                   1, 0.705882352941, 0.0156862745098, 0.149019607843]
  },
  { "Name" : "Grey", "ColorSpace" : "RGB", "RGBPoints" : [-1000, 0, 0, 0, 3000, 1, 1, 1] }
]"#;

    #[test]
    fn maps_are_chosen_by_name_and_rescaled_on_request() {
        let p = parse_color_map(COOL_TO_WARM, "m.json", Some("Cool to Warm"), None).unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(p[1], ColorPoint { x: 0.5, rgb: [0.865; 3] });
        let r = parse_color_map(COOL_TO_WARM, "m.json", Some("Cool to Warm"), Some((-1000.0, 1000.0))).unwrap();
        assert_eq!(r.iter().map(|p| p.x).collect::<Vec<_>>(), [-1000.0, 0.0, 1000.0]);
        let g = parse_color_map(COOL_TO_WARM, "m.json", Some("Grey"), None).unwrap();
        assert_eq!(g[0], ColorPoint { x: -1000.0, rgb: [0.0; 3] });
        let one = r#"{"Name": "x", "RGBPoints": [0, 1, 0, 0]}"#;
        assert_eq!(parse_color_map(one, "one.json", None, None).unwrap().len(), 1);
    }

    #[test]
    fn bad_maps_name_the_file_and_field() {
        let cases = [
            ("[1, 2", None, "bad.json:1: JSON: expected a ParaView colour map"),
            ("42", None, "bad.json: JSON: expected a list of colour maps"),
            (COOL_TO_WARM, None, "bad.json: Name: expected one map, or color_map_name naming one of them, found 2 maps"),
            (COOL_TO_WARM, Some("Jet"), "bad.json: Name: expected a map called \"Jet\", found the maps"),
            (r#"[{"Name": "a", "RGBPoints": [0, 1, 0]}]"#, None, "bad.json: [0].RGBPoints: expected x, r, g, b"),
            (r#"[{"Name": "a", "RGBPoints": [0, 1, "x", 0]}]"#, None, "bad.json: [0].RGBPoints: expected"),
            (r#"[{"Name": "a", "RGBPoints": [0, 1, 0, 0, 5, 2, 0, 0]}]"#, None, "bad.json: [0].RGBPoints[1]: expected r, g, b in [0, 1]"),
            (r#"[{"Name": "a", "IndexedColors": [1, 0, 0]}]"#, None, "bad.json: [0].RGBPoints: expected x, r, g, b, … (a multiple of 4 finite numbers, r, g, b in [0, 1]), found an indexed map"),
        ];
        for (text, name, want) in cases {
            let e = parse_color_map(text, "bad.json", name, None).unwrap_err().to_string();
            assert!(e.contains(want), "{e:?} lacks {want:?}");
        }
        let e = load_color_map(Path::new("/nonexistent/m.json"), None, None).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/m.json: file: expected a readable ParaView colour-map JSON file"), "{e}");
    }
}
