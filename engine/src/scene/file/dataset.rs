//! `[dataset]` and `[[datasets]]` tables: where each volume comes from (a
//! file or the phantom), its name and its registration.

use std::ops::Range;
use std::path::PathBuf;

use glam::{DMat3, DMat4};
use toml::Spanned;

use super::check::{fmt_list, Checker, FieldError};
use super::raw::{Field, RawDataset, RawPhantom, RawSeries};
use crate::scene::region::MAX_DATASETS;
use crate::volume::{DicomOptions, SeriesPick, DEFAULT_SUPERSAMPLING, MAX_SUPERSAMPLING};

/// Largest phantom side, and most phantom voxels in all (2 GiB of u16).
pub const PHANTOM_SIDE_MAX: u32 = 4096;
pub const PHANTOM_VOXELS_MAX: u64 = 1 << 30;

/// The name the context's `[dataset]` goes by when it has no `name`.
pub const CONTEXT_DATASET_NAME: &str = "context";

/// Where the dataset comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum DatasetSpec {
    /// A volume file, as written in the scene (relative to the scene file's folder).
    Path(PathBuf),
    /// The built-in Shepp–Logan phantom, anti-aliased with `supersampling`
    /// rows per voxel side (0: point sampled at the voxel centres).
    Phantom { dims: [u32; 3], spacing: [f64; 3], supersampling: u32 },
    /// DICOM data (a folder, DICOMDIR or file) with `series` or
    /// `allow_irregular` given; a plain `path` to DICOM data is a `Path`.
    Dicom { path: PathBuf, options: DicomOptions },
}

/// A further dataset of a scene (dataset 1, 2, …), before it is loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetEntry {
    /// What regions call it by (`region.dataset`).
    pub name: String,
    pub source: DatasetSpec,
    /// patient = registration × index_to_patient; `None`: the identity.
    pub registration: Option<DMat4>,
}

/// A `[dataset]` or `[[datasets]]` table, checked.
pub(super) struct CheckedDataset {
    pub name: Option<String>,
    pub source: DatasetSpec,
    pub registration: Option<DMat4>,
}

/// `key` is how messages name the table (`dataset`, `datasets[1]`).
pub(super) fn dataset(cx: &Checker, raw: Spanned<RawDataset>, key: &str) -> Result<CheckedDataset, FieldError> {
    let span = raw.span();
    let RawDataset { name, path, phantom, registration: reg, series, allow_irregular } = raw.into_inner();
    let name = match name {
        None => None,
        Some(n) if n.get_ref().trim().is_empty() => {
            return Err(cx.at(&n, &format!("{key}.name"), "a non-empty name", format!("{:?}", n.get_ref())))
        }
        Some(n) => Some(n.into_inner()),
    };
    let registration = reg.as_ref().map(|r| registration(cx, r, &format!("{key}.registration"))).transpose()?;
    let source = dataset_source(cx, span, path, phantom, key)?;
    let source = dicom_options(cx, source, series, allow_irregular, key)?;
    Ok(CheckedDataset { name, source, registration })
}

/// `series` and `allow_irregular`: keys of a DICOM `path` only.
fn dicom_options(
    cx: &Checker,
    source: DatasetSpec,
    series: Field<RawSeries>,
    allow_irregular: Field<bool>,
    key: &str,
) -> Result<DatasetSpec, FieldError> {
    let given = match (&series, &allow_irregular) {
        (Some(s), _) => ("series", s.span()),
        (None, Some(a)) => ("allow_irregular", a.span()),
        (None, None) => return Ok(source),
    };
    let path = match source {
        DatasetSpec::Path(path) => path,
        _ => {
            let (k, span) = given;
            return Err(cx.error(Some(span), &format!("{key}.{k}"), "a `path` to DICOM data beside it", "a phantom"));
        }
    };
    let series = match series {
        None => None,
        Some(s) => Some(match s.get_ref() {
            RawSeries::Number(n) if *n >= 1 => SeriesPick::Number(*n as usize),
            RawSeries::Uid(u) if !u.trim().is_empty() => SeriesPick::Uid(u.trim().to_string()),
            RawSeries::Number(n) => {
                return Err(cx.at(&s, &format!("{key}.series"), "a series number from 1 (see `loupe info`)", n))
            }
            RawSeries::Uid(u) => {
                return Err(cx.at(&s, &format!("{key}.series"), "a Series Instance UID", format!("{u:?}")))
            }
        }),
    };
    let allow_irregular = allow_irregular.is_some_and(|a| *a.get_ref());
    Ok(DatasetSpec::Dicom { path, options: DicomOptions { series, allow_irregular, ..DicomOptions::default() } })
}

fn dataset_source(
    cx: &Checker,
    span: Range<usize>,
    path: Field<String>,
    phantom: Field<RawPhantom>,
    key: &str,
) -> Result<DatasetSpec, FieldError> {
    match (path, phantom) {
        (Some(_), Some(p)) => Err(cx.at(&p, key, "exactly one of `path` or `phantom`", "both")),
        (None, None) => Err(cx.error(Some(span), key, "exactly one of `path` or `phantom`", "neither")),
        (Some(p), None) => {
            if p.get_ref().is_empty() {
                Err(cx.at(&p, &format!("{key}.path"), "a volume file name", "\"\""))
            } else {
                Ok(DatasetSpec::Path(PathBuf::from(p.into_inner())))
            }
        }
        (None, Some(p)) => {
            let p = p.into_inner();
            let dims = match &p.dims {
                None => [128; 3],
                Some(v) => match v.get_ref().as_slice() {
                    &[x, y, z] if [x, y, z].iter().all(|&n| (1..=PHANTOM_SIDE_MAX as i64).contains(&n)) => {
                        [x as u32, y as u32, z as u32]
                    }
                    other => {
                        let found: Vec<String> = other.iter().map(i64::to_string).collect();
                        return Err(cx.at(
                            v,
                            &format!("{key}.phantom.dims"),
                            format!("three integers in 1..={PHANTOM_SIDE_MAX}"),
                            format!("[{}]", found.join(", ")),
                        ));
                    }
                },
            };
            if let Some(v) = &p.dims {
                let count: u64 = dims.iter().map(|&d| d as u64).product();
                if count > PHANTOM_VOXELS_MAX {
                    return Err(cx.at(
                        v,
                        &format!("{key}.phantom.dims"),
                        format!("at most {PHANTOM_VOXELS_MAX} voxels in all"),
                        count,
                    ));
                }
            }
            let spacing = match &p.spacing {
                None => [1.0; 3],
                Some(v) => match v.get_ref().as_slice() {
                    &[x, y, z] if [x, y, z].iter().all(|s| s.is_finite() && *s > 0.0) => [x, y, z],
                    other => {
                        return Err(cx.at(
                            v,
                            &format!("{key}.phantom.spacing"),
                            "three positive numbers (mm)",
                            fmt_list(other),
                        ))
                    }
                },
            };
            let supersampling = match &p.supersampling {
                None => DEFAULT_SUPERSAMPLING,
                Some(v) => match *v.get_ref() {
                    n if (0..=MAX_SUPERSAMPLING as i64).contains(&n) => n as u32,
                    n => {
                        return Err(cx.at(
                            v,
                            &format!("{key}.phantom.supersampling"),
                            format!("an integer in 0..={MAX_SUPERSAMPLING} (0: no anti-aliasing)"),
                            n,
                        ))
                    }
                },
            };
            Ok(DatasetSpec::Phantom { dims, spacing, supersampling })
        }
    }
}

/// `[[datasets]]`: at most `MAX_DATASETS - 1`, each named, no two names alike.
pub(super) fn further_datasets(
    cx: &Checker,
    raw: Vec<Spanned<RawDataset>>,
    context_name: &str,
) -> Result<Vec<DatasetEntry>, FieldError> {
    if let Some(extra) = raw.get(MAX_DATASETS - 1) {
        return Err(cx.at(
            extra,
            "datasets",
            format!("at most {} [[datasets]] tables ({MAX_DATASETS} datasets with [dataset])", MAX_DATASETS - 1),
            raw.len(),
        ));
    }
    let mut out: Vec<DatasetEntry> = Vec::with_capacity(raw.len());
    for (i, d) in raw.into_iter().enumerate() {
        let key = format!("datasets[{i}]");
        let span = d.span();
        let name_span = d.get_ref().name.as_ref().map(|n| n.span());
        let checked = dataset(cx, d, &key)?;
        let Some(name) = checked.name else {
            return Err(cx.error(Some(span), &format!("{key}.name"), "a name for regions to use", "none"));
        };
        if name == context_name || out.iter().any(|o| o.name == name) {
            return Err(cx.error(
                name_span,
                &format!("{key}.name"),
                "a name no other dataset has",
                format!("{name:?} again"),
            ));
        }
        out.push(DatasetEntry { name, source: checked.source, registration: checked.registration });
    }
    Ok(out)
}

/// A 4 × 4 affine, row-major: four rows of four finite numbers, the last
/// `[0, 0, 0, 1]`, invertible.
fn registration(cx: &Checker, v: &Spanned<Vec<Spanned<Vec<f64>>>>, key: &str) -> Result<DMat4, FieldError> {
    let expected = "a 4 x 4 affine matrix, row-major: [[a, b, c, tx], [d, e, f, ty], [g, h, i, tz], [0, 0, 0, 1]]";
    let rows = v.get_ref();
    if rows.len() != 4 {
        return Err(cx.at(v, key, expected, format!("{} rows", rows.len())));
    }
    let mut m = [[0.0; 4]; 4];
    for (r, row) in rows.iter().enumerate() {
        match row.get_ref().as_slice() {
            &[a, b, c, d] if [a, b, c, d].iter().all(|x| x.is_finite()) => m[r] = [a, b, c, d],
            other => return Err(cx.at(row, &format!("{key}[{r}]"), "four finite numbers", fmt_list(other))),
        }
    }
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(cx.at(&rows[3], &format!("{key}[3]"), "[0, 0, 0, 1] (an affine matrix)", fmt_list(&m[3])));
    }
    // Columns of the transpose are the rows as written.
    let matrix = DMat4::from_cols_array_2d(&m).transpose();
    let linear = DMat3::from_mat4(matrix);
    let scale = linear.to_cols_array().iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    let det = linear.determinant();
    if det.is_nan() || det.abs() <= 1e-12 * scale.powi(3) || !matrix.inverse().is_finite() {
        return Err(cx.at(v, key, "an invertible matrix", format!("determinant {det}")));
    }
    Ok(matrix)
}
