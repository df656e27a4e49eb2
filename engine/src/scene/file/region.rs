//! `[[region]]` and `[[selection]]` tables: what is shown where above the
//! context (a lens or a dataset's hull, with its own transfer function and
//! shading), and the editing selections above every region.

use glam::{DQuat, DVec3};
use toml::Spanned;

use super::check::{one_of, Checker, FieldError};
use super::lens::{lens_spec, LensShapeSpec};
use super::quality::{hull_vertices, shading, DEFAULT_HULL_VERTICES};
use super::raw::{Field, RawRegion, RawSelection};
use super::transfer::transfer;
use crate::edit::EditMode;
use crate::scene::quality::Shading;
use crate::scene::region::{Selection, MAX_REGIONS};
use crate::scene::transfer::TransferFunction;

/// A region of the scene file, before its lens is placed.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionSpec {
    pub name: String,
    /// 0: the context's dataset; i ≥ 1: `SceneSpec::datasets[i - 1]`.
    pub dataset: usize,
    pub tf: TransferFunction,
    pub shading: Option<Shading>,
    pub source: RegionSourceSpec,
}

#[derive(Clone, Debug, PartialEq)]
pub enum RegionSourceSpec {
    Lens {
        shape: LensShapeSpec,
        /// `None`: the context volume's centre (after its registration).
        center: Option<DVec3>,
        rotation: DQuat,
    },
    /// The region's dataset's proxy hull with about this many vertices.
    Hull { vertices: u32 },
}

/// Most `[[region]]` tables: the context is a region too.
pub const MAX_REGION_TABLES: usize = MAX_REGIONS - 1;

/// `[[region]]`, highest priority first. `names` are the datasets' names,
/// the context's first; `default_shading` is `[quality]`'s.
pub(super) fn regions(
    cx: &Checker,
    raw: Vec<Spanned<RawRegion>>,
    names: &[&str],
    default_shading: Option<Shading>,
) -> Result<Vec<RegionSpec>, FieldError> {
    if let Some(extra) = raw.get(MAX_REGION_TABLES) {
        return Err(cx.at(
            extra,
            "region",
            format!("at most {MAX_REGION_TABLES} [[region]] tables ({MAX_REGIONS} regions with the context)"),
            raw.len(),
        ));
    }
    raw.into_iter().enumerate().map(|(i, r)| region(cx, r, &format!("region[{i}]"), names, default_shading)).collect()
}

/// A region's or selection's `name`; `key` (`region[2]`) when it has none.
fn table_name(cx: &Checker, name: Field<String>, key: &str) -> Result<String, FieldError> {
    match name {
        None => Ok(key.to_string()),
        Some(n) if n.get_ref().trim().is_empty() => {
            Err(cx.at(&n, &format!("{key}.name"), "a non-empty name", format!("{:?}", n.get_ref())))
        }
        Some(n) => Ok(n.into_inner()),
    }
}

/// A region's or selection's `dataset`, by name; the context's when none.
fn dataset_index(cx: &Checker, dataset: &Field<String>, key: &str, names: &[&str]) -> Result<usize, FieldError> {
    match dataset {
        None => Ok(0),
        Some(d) => names.iter().position(|n| *n == d.get_ref()).ok_or_else(|| {
            let expected = format!("a dataset's name: {}", one_of(names));
            cx.at(d, &format!("{key}.dataset"), expected, format!("{:?}", d.get_ref()))
        }),
    }
}

fn region(
    cx: &Checker,
    raw: Spanned<RawRegion>,
    key: &str,
    names: &[&str],
    default_shading: Option<Shading>,
) -> Result<RegionSpec, FieldError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let name = table_name(cx, raw.name, key)?;
    let dataset = dataset_index(cx, &raw.dataset, key, names)?;
    let (tf, preset_shading) = match raw.transfer {
        Some(t) => transfer(cx, t, &format!("{key}.transfer"))?,
        None => {
            return Err(cx.error(
                Some(span),
                &format!("{key}.transfer"),
                "a transfer function: `transfer = { preset = ... }` or a [region.transfer] table",
                "none",
            ))
        }
    };
    let shading = match raw.shading {
        None => default_shading,
        Some(s) => shading(cx, s.into_inner(), preset_shading.unwrap_or_default(), &format!("{key}.shading"))?,
    };
    let source = match (raw.lens, raw.hull) {
        (Some(_), Some(h)) => {
            return Err(cx.at(&h, key, "exactly one of `lens` or `hull = true`", "both"));
        }
        (None, None) => {
            return Err(cx.error(Some(span), key, "exactly one of `lens` or `hull = true`", "neither"));
        }
        (None, Some(h)) if !*h.get_ref() => {
            return Err(cx.at(
                &h,
                &format!("{key}.hull"),
                "true (a region shaped like its dataset), or a `lens` instead",
                "false",
            ));
        }
        (None, Some(_)) => {
            let vertices = match &raw.hull_vertices {
                None => DEFAULT_HULL_VERTICES,
                Some(v) => hull_vertices(cx, v, &format!("{key}.hull_vertices"))?,
            };
            RegionSourceSpec::Hull { vertices }
        }
        (Some(lens), None) => {
            if let Some(v) = &raw.hull_vertices {
                return Err(cx.at(v, &format!("{key}.hull_vertices"), "no hull_vertices with a lens", v.get_ref()));
            }
            lens_spec(cx, lens, &format!("{key}.lens"))?
        }
    };
    Ok(RegionSpec { name, dataset, tf, shading, source })
}

/// A `[[selection]]` table: `mode` erase (nothing else but `name` and
/// `vertices`) or select (with `transfer`, and optionally `dataset` and
/// `shading`, as a region's).
pub(super) fn selection(
    cx: &Checker,
    raw: Spanned<RawSelection>,
    key: &str,
    names: &[&str],
    default_shading: Option<Shading>,
) -> Result<Selection, FieldError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let name = table_name(cx, raw.name, key)?;
    let vertices = match &raw.vertices {
        None => DEFAULT_HULL_VERTICES,
        Some(v) => hull_vertices(cx, v, &format!("{key}.vertices"))?,
    };
    let Some(mode) = &raw.mode else {
        return Err(cx.error(Some(span), &format!("{key}.mode"), one_of(&["erase", "select"]), "none"));
    };
    match cx.choice(mode, &format!("{key}.mode"), &["erase", "select"])? {
        "erase" => {
            let extra = [
                raw.dataset.as_ref().map(|d| ("dataset", d.span())),
                raw.transfer.as_ref().map(|t| ("transfer", t.span())),
                raw.shading.as_ref().map(|s| ("shading", s.span())),
            ];
            if let Some((field, at)) = extra.into_iter().flatten().next() {
                return Err(cx.error(
                    Some(at),
                    &format!("{key}.{field}"),
                    "no dataset, transfer or shading in an erase selection (it shows nothing)",
                    field,
                ));
            }
            Ok(Selection::erase(&name, vertices))
        }
        _ => {
            let dataset = dataset_index(cx, &raw.dataset, key, names)?;
            let Some(t) = raw.transfer else {
                return Err(cx.error(
                    Some(span),
                    &format!("{key}.transfer"),
                    "a transfer function for what the selection shows",
                    "none",
                ));
            };
            let (tf, preset_shading) = transfer(cx, t, &format!("{key}.transfer"))?;
            let shading = match raw.shading {
                None => default_shading,
                Some(s) => shading(cx, s.into_inner(), preset_shading.unwrap_or_default(), &format!("{key}.shading"))?,
            };
            Ok(Selection { name, mode: EditMode::Select, dataset, tf, shading, vertices })
        }
    }
}
