//! The scene file as serde reads it: one struct a table, each denying
//! unknown keys, every scalar `Spanned` so that a range error can name its
//! line. Nothing is checked here; the tables' own modules do that.

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

/// A key that may be left out, with where it was written.
pub(crate) type Field<T> = Option<Spanned<T>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub image: Option<RawImage>,
    pub dataset: Option<Spanned<RawDataset>>,
    pub datasets: Option<Vec<Spanned<RawDataset>>>,
    pub transfer: Option<Spanned<RawTransfer>>,
    pub region: Option<Vec<Spanned<RawRegion>>>,
    pub selection: Option<Vec<Spanned<RawSelection>>>,
    pub kiosk: Option<RawKiosk>,
    pub camera: Option<RawCamera>,
    pub quality: Option<RawQuality>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawImage {
    pub width: Field<i64>,
    pub height: Field<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDataset {
    pub name: Field<String>,
    pub path: Field<String>,
    pub phantom: Field<RawPhantom>,
    pub registration: Field<Vec<Spanned<Vec<f64>>>>,
    /// DICOM only: which series (`"UID"` or its number in `loupe info`).
    pub series: Field<RawSeries>,
    /// DICOM only: resample unevenly spaced slices instead of refusing them.
    pub allow_irregular: Field<bool>,
}

#[derive(Deserialize)]
#[serde(untagged)]
pub enum RawSeries {
    Number(i64),
    Uid(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRegion {
    pub name: Field<String>,
    pub dataset: Field<String>,
    pub transfer: Option<Spanned<RawTransfer>>,
    pub shading: Field<RawShading>,
    pub lens: Option<Spanned<RawLens>>,
    pub hull: Field<bool>,
    pub hull_vertices: Field<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawKiosk {
    pub input: Field<String>,
    pub layout: Field<String>,
    pub budget_ms: Field<f64>,
    pub floor_scale: Field<f64>,
    pub floor_step: Field<f64>,
    pub exit_chord: Field<String>,
    pub save_chord: Field<String>,
    pub chords: Option<RawKioskActions>,
    pub gestures: Option<RawKioskActions>,
    pub lens_presets: Option<Vec<Spanned<RawTransfer>>>,
    pub states: Field<Vec<Spanned<String>>>,
    pub lens_step: Field<f64>,
    pub undo_budget_mb: Field<f64>,
}

/// `[kiosk.chords]` and `[kiosk.gestures]`: one entry per control.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawKioskActions {
    pub undo: Field<String>,
    pub redo: Field<String>,
    pub next_preset: Field<String>,
    pub grow_lens: Field<String>,
    pub shrink_lens: Field<String>,
    pub next_state: Field<String>,
}

impl RawKioskActions {
    /// The entries in `kiosk::controls::Action::ALL`'s order.
    pub fn entries(&self) -> [&Field<String>; 6] {
        [&self.undo, &self.redo, &self.next_preset, &self.grow_lens, &self.shrink_lens, &self.next_state]
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSelection {
    pub name: Field<String>,
    pub mode: Field<String>,
    pub dataset: Field<String>,
    pub transfer: Option<Spanned<RawTransfer>>,
    pub shading: Field<RawShading>,
    pub vertices: Field<i64>,
}

/// Declares a lens table's serde mirror: the shape keys, which scene and
/// stroke files spell alike and [`lens_shape`](super::lens_shape) checks,
/// then the file's own keys. One list, so both files read the same shapes.
macro_rules! lens_table {
    ($(#[$attr:meta])* $name:ident { $($key:ident: $ty:ty),* $(,)? }) => {
        $(#[$attr])*
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            pub shape: $crate::scene::Field<String>,
            pub radius: $crate::scene::Field<f64>,
            pub size: $crate::scene::Field<Vec<f64>>,
            pub height: $crate::scene::Field<f64>,
            pub semi_axes: $crate::scene::Field<Vec<f64>>,
            pub path: $crate::scene::Field<String>,
            pub tolerance: $crate::scene::Field<f64>,
            $(pub $key: $ty,)*
        }

        impl $name {
            pub fn shape_keys(&self) -> $crate::scene::LensKeys<'_> {
                $crate::scene::LensKeys {
                    shape: &self.shape,
                    radius: &self.radius,
                    size: &self.size,
                    height: &self.height,
                    semi_axes: &self.semi_axes,
                    path: &self.path,
                    tolerance: &self.tolerance,
                }
            }
        }
    };
}
pub(crate) use lens_table;

lens_table! {
    /// A region's lens: its shape, and where it is.
    RawLens { center: Field<Vec<f64>>, rotation_deg: Field<Vec<f64>> }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPhantom {
    pub dims: Field<Vec<i64>>,
    pub spacing: Field<Vec<f64>>,
    pub supersampling: Field<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTransfer {
    pub preset: Field<String>,
    pub slicer_vp: Field<String>,
    pub color: Field<Vec<Spanned<Vec<f64>>>>,
    pub color_map: Field<String>,
    pub color_map_name: Field<String>,
    pub color_map_range: Field<Vec<f64>>,
    pub opacity: Field<Vec<Spanned<Vec<f64>>>>,
    pub shift: Field<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCamera {
    pub target: Field<Vec<f64>>,
    pub view: Field<String>,
    pub eye: Field<Vec<f64>>,
    pub up: Field<Vec<f64>>,
    pub distance: Field<f64>,
    pub projection: Field<String>,
    pub fov_y_deg: Field<f64>,
    pub height_mm: Field<f64>,
    pub near: Field<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawQuality {
    pub step: Field<f64>,
    pub ert: Field<f64>,
    pub jitter: Field<bool>,
    pub shading: Field<RawShading>,
    pub mode: Field<String>,
    pub opacity_unit_mm: Field<f64>,
    pub proxy: Field<String>,
    pub hull_vertices: Field<i64>,
    pub skip: Field<bool>,
    pub gradient: Field<String>,
    pub shade_floor: Field<f64>,
}

/// `shading = true | false | { ambient, diffuse, specular, shininess }`.
pub enum RawShading {
    Flag(bool),
    Params(RawShadingParams),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawShadingParams {
    pub ambient: Field<f64>,
    pub diffuse: Field<f64>,
    pub specular: Field<f64>,
    pub shininess: Field<f64>,
}

impl<'de> Deserialize<'de> for RawShading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawShading;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("true, false or a table { ambient, diffuse, specular, shininess }")
            }
            fn visit_bool<E: de::Error>(self, b: bool) -> Result<RawShading, E> {
                Ok(RawShading::Flag(b))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RawShading, A::Error> {
                RawShadingParams::deserialize(de::value::MapAccessDeserializer::new(map)).map(RawShading::Params)
            }
        }
        d.deserialize_any(V)
    }
}
