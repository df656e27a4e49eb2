//! The field checker: turns the values serde read into checked ones, and
//! writes what is wrong as a [`FieldError`] (file, line, key, expected,
//! found). Scene, animation and stroke files all check their fields with
//! it, so their messages read alike.

use std::fmt::Display;
use std::ops::Range;
use std::path::Path;

use glam::{DQuat, DVec3};
use toml::Spanned;

use super::lens::rotation_xyz_deg;

/// A value that is not what its key takes: the one error every Loupe TOML
/// file (scene, animation, stroke) gives for a bad field. `line` is `None`
/// where the whole file is at fault (a missing table).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}{}: {key}: expected {expected}, found {found}", line_suffix(.line))]
pub struct FieldError {
    pub file: String,
    pub line: Option<usize>,
    pub key: String,
    pub expected: String,
    pub found: String,
}

fn line_suffix(line: &Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

/// The text being checked, for messages, and the folder its relative file
/// names (a transfer table's `slicer_vp`, `color_map`) are read from.
pub(crate) struct Checker<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
    pub(crate) base: &'a Path,
}

impl Checker<'_> {
    pub(crate) fn line(&self, span: Range<usize>) -> usize {
        let end = span.start.min(self.text.len());
        self.text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
    }

    pub(crate) fn error(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        expected: impl Into<String>,
        found: impl Display,
    ) -> FieldError {
        FieldError {
            file: self.file.to_string(),
            line: span.map(|s| self.line(s)),
            key: key.to_string(),
            expected: expected.into(),
            found: found.to_string(),
        }
    }

    pub(crate) fn at<T>(
        &self,
        v: &Spanned<T>,
        key: &str,
        expected: impl Into<String>,
        found: impl Display,
    ) -> FieldError {
        self.error(Some(v.span()), key, expected, found)
    }

    /// A finite number satisfying `ok`.
    pub(crate) fn number(
        &self,
        v: &Spanned<f64>,
        key: &str,
        expected: &str,
        ok: impl Fn(f64) -> bool,
    ) -> Result<f64, FieldError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.at(v, key, expected, x))
        }
    }

    pub(crate) fn positive(&self, v: &Spanned<f64>, key: &str) -> Result<f64, FieldError> {
        self.number(v, key, "a positive number", |x| x > 0.0)
    }

    pub(crate) fn point(&self, v: &Spanned<Vec<f64>>, key: &str) -> Result<DVec3, FieldError> {
        match v.get_ref().as_slice() {
            &[x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(DVec3::new(x, y, z)),
            other => Err(self.at(v, key, "three finite numbers [x, y, z] (mm)", fmt_list(other))),
        }
    }

    /// `rotation_deg = [rx, ry, rz]`, as [`rotation_xyz_deg`] reads it.
    pub(crate) fn rotation_deg(&self, v: &Spanned<Vec<f64>>, key: &str) -> Result<DQuat, FieldError> {
        match v.get_ref().as_slice() {
            &[x, y, z] if [x, y, z].iter().all(|a| a.is_finite()) => Ok(rotation_xyz_deg([x, y, z])),
            other => Err(self.at(v, key, "three finite angles [rx, ry, rz] (degrees)", fmt_list(other))),
        }
    }

    /// One of `names`, as written.
    pub(crate) fn choice<'n>(&self, v: &Spanned<String>, key: &str, names: &[&'n str]) -> Result<&'n str, FieldError> {
        let s = v.get_ref();
        names.iter().find(|n| **n == s).copied().ok_or_else(|| self.at(v, key, one_of(names), format!("{s:?}")))
    }
}

pub(crate) fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match quoted.as_slice() {
        [one] => one.clone(),
        [a, b] => format!("{a} or {b}"),
        _ => format!("one of {}", quoted.join(", ")),
    }
}

pub(crate) fn fmt_list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(", "))
}

pub(crate) fn fmt_vec(v: DVec3) -> String {
    fmt_list(&v.to_array())
}
