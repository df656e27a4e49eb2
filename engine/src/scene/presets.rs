//! 3D Slicer's volume rendering presets, by name: transfer functions and
//! shading that users of Slicer already know.
//!
//! The table is `slicer_presets.rs`, generated from Slicer's own
//! `Modules/Loadable/VolumeRendering/Resources/presets.xml` by
//! `tools/gen/slicer_presets.py`: every `VolumeProperty` with its
//! `scalarOpacity`, `colorTransfer`, `gradientOpacity`, `shade`, `ambient`,
//! `diffuse`, `specular`, `specularPower` and `interpolation`. Loupe renders
//! the scalar opacity, colour and lighting; the gradient opacity is kept as
//! data but not rendered (it is constant 1 in most presets), and every
//! preset interpolates linearly, as Loupe does.

use super::quality::Shading;
use super::slicer_presets::PRESETS;
pub use super::slicer_presets::PRESET_NAMES;
use super::transfer::{ColorPoint, OpacityPoint, TransferFunction};

/// How Slicer samples the volume for a preset (vtkVolumeProperty's
/// interpolation type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Nearest,
    Linear,
}

/// One preset: control points over the physical value (Hounsfield units for
/// the CT presets), and Slicer's shading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset {
    pub name: &'static str,
    /// (value, opacity per opacity unit).
    pub opacity: &'static [(f64, f64)],
    /// (value, linear RGB).
    pub color: &'static [(f64, [f64; 3])],
    /// (gradient magnitude, opacity factor): Slicer's, not rendered by Loupe.
    pub gradient_opacity: &'static [(f64, f64)],
    /// Whether Slicer turns shading on for this preset.
    pub shade: bool,
    /// Slicer's lighting coefficients (used when shading is on); `shininess`
    /// is Slicer's specular power.
    pub shading: Shading,
    pub interpolation: Interpolation,
}

/// The preset's table entry; names match ignoring ASCII case.
pub fn preset_info(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name.eq_ignore_ascii_case(name))
}

/// The preset's transfer function and Slicer's shading coefficients for it
/// (whether Slicer turns shading on is [`Preset::shade`]).
pub fn preset(name: &str) -> Option<(TransferFunction, Shading)> {
    let p = preset_info(name)?;
    Some((p.transfer_function(), p.shading))
}

impl Preset {
    pub fn transfer_function(&self) -> TransferFunction {
        TransferFunction {
            color: self.color.iter().map(|&(x, rgb)| ColorPoint { x, rgb }).collect(),
            opacity: self.opacity.iter().map(|&(x, a)| OpacityPoint { x, a }).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_has_a_valid_preset() {
        assert_eq!(PRESETS.map(|p| p.name), PRESET_NAMES);
        for name in PRESET_NAMES {
            let (tf, _) = preset(name).unwrap();
            // Valid and already sorted: `new` would reject bad points and
            // sorting must not reorder them.
            let checked = TransferFunction::new(tf.color.clone(), tf.opacity.clone()).unwrap();
            assert_eq!(checked, tf, "{name}");
        }
        assert!(preset("ct-bone").is_some());
        assert!(preset("CT-Skin").is_none());
    }

    #[test]
    fn ct_bone_is_clear_below_soft_tissue_and_dense_in_bone() {
        let (tf, sh) = preset("CT-Bone").unwrap();
        assert_eq!(tf.eval(-1000.0)[3], 0.0);
        assert_eq!(tf.eval(-16.4458)[3], 0.0);
        assert!((tf.eval(641.385)[3] - 0.715686).abs() < 1e-12);
        assert!(tf.eval(300.0)[3] > 0.3);
        assert_eq!(tf.transparent_below(), Some(-16.4458));
        assert_eq!(tf.domain(), (-3024.0, 3071.0));
        assert_eq!(sh, Shading::default());
        assert!(preset_info("CT-Bone").unwrap().shade);
        assert!(!preset_info("CT-Soft-Tissue").unwrap().shade);
    }

    #[test]
    fn mr_default_ramps_up_from_twenty() {
        let (tf, sh) = preset("MR-Default").unwrap();
        assert_eq!(tf.transparent_below(), Some(20.0));
        assert!((tf.eval(80.0)[3] - 0.225).abs() < 1e-12);
        assert_eq!(tf.eval(5000.0), [1.0, 1.0, 1.0, 0.5]);
        assert_eq!((sh.ambient, sh.diffuse, sh.specular), (0.2, 1.0, 0.0));
    }

    /// Copied from presets.xml (commit 74c1358): per preset an opacity point,
    /// the last colour point, [ambient, diffuse, specular, specularPower] and
    /// shade.
    type Row = (&'static str, (f64, f64), (f64, [f64; 3]), [f64; 4], bool);
    #[rustfmt::skip]
    const FROM_XML: [Row; 31] = [
        ("CT-AAA", (419.736, 0.833333), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-AAA2", (1578.73, 0.8125), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Bone", (641.385, 0.715686), (3071.0, [1.0, 1.0, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Bones", (278.93, 0.190476), (953.0, [1.0, 0.3, 0.3]), [0.2, 1.0, 0.0, 1.0], true),
        ("CT-Cardiac", (260.439, 0.848214), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Cardiac2", (1587.0, 0.754902), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Cardiac3", (1224.16, 0.607143), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Chest-Contrast-Enhanced", (439.291, 0.625), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Chest-Vessels", (439.291, 0.625), (3071.0, [0.827451, 0.658824, 1.0]), [0.2, 1.0, 0.0, 1.0], true),
        ("CT-Coronary-Arteries", (478.693, 0.776786), (3661.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], false),
        ("CT-Coronary-Arteries-2", (384.347, 0.830357), (3661.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], true),
        ("CT-Coronary-Arteries-3", (584.878, 0.866071), (3661.0, [1.0, 1.0, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Cropped-Volume-Bone", (1050.0, 1.0), (3661.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], false),
        ("CT-Fat", (101.2, 0.0), (2952.0, [1.0, 0.300267, 0.299886]), [0.2, 1.0, 0.0, 1.0], false),
        ("CT-Liver-Vasculature", (1197.95, 0.839286), (3661.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], false),
        ("CT-Lung", (-399.0, 0.0), (2952.0, [1.0, 0.3, 0.3]), [0.2, 1.0, 0.0, 1.0], true),
        ("CT-MIP", (700.0, 1.0), (3071.0, [1.0, 1.0, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Muscle", (419.736, 0.833333), (3071.0, [0.827451, 0.658824, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-Pulmonary-Arteries", (447.798, 0.830357), (3592.73, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], true),
        ("CT-Soft-Tissue", (240.0, 1.0), (3661.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], false),
        ("CT-Air", (-500.0, 0.0), (3071.0, [0.0, 0.0, 0.0]), [0.1, 0.9, 0.2, 10.0], true),
        ("CT-X-ray", (1500.0, 0.05), (3071.0, [1.0, 1.0, 1.0]), [0.1, 0.9, 0.2, 10.0], false),
        ("MR-Angio", (200.873, 0.732143), (3661.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], true),
        ("MR-Default", (220.0, 0.375), (1024.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], true),
        ("MR-MIP", (416.637, 1.0), (2800.0, [1.0, 1.0, 1.0]), [0.2, 1.0, 0.0, 1.0], false),
        ("MR-T2-Brain", (412.406, 1.0), (641.0, [1.0, 1.0, 1.0]), [0.3, 0.6, 0.5, 40.0], true),
        ("DTI-FA-Brain", (0.9950, 0.0), (0.9950, [1.0, 0.0, 0.0]), [0.3, 0.9, 0.5, 40.0], true),
        ("US-Fetal", (255.0, 0.8), (270.0, [0.694, 0.478, 0.396]), [0.1, 0.9, 0.2, 10.0], true),
        ("uCT-Bone-8bit", (157.723983764648, 1.0), (313.599822998047, [1.0, 1.0, 1.0]), [0.3, 0.6, 0.2, 40.0], true),
        ("uCT-Bone-16bit", (59866.8515625, 1.0), (99135.0, [1.0, 1.0, 1.0]), [0.3, 0.6, 0.2, 40.0], true),
        ("uCT-Skull", (806.920776367188, 1.0), (1024.0, [1.0, 1.0, 1.0]), [0.1, 0.9, 0.2, 10.0], true),
    ];

    #[test]
    fn every_preset_holds_slicers_points_and_lighting() {
        assert_eq!(FROM_XML.len(), PRESET_NAMES.len());
        for (name, op, cp, light, shade) in FROM_XML {
            let p = preset_info(name).unwrap_or_else(|| panic!("{name} missing"));
            assert!(p.opacity.contains(&op), "{name}: {op:?} not in {:?}", p.opacity);
            assert_eq!(p.color.last(), Some(&cp), "{name}");
            let s = p.shading;
            assert_eq!([s.ambient, s.diffuse, s.specular, s.shininess], light, "{name}");
            assert_eq!(p.shade, shade, "{name}");
            assert_eq!(p.interpolation, Interpolation::Linear, "{name}");
            // Past the last point the colour is the last point's.
            let rgb = p.transfer_function().eval(cp.0 + 1.0);
            assert_eq!([rgb[0], rgb[1], rgb[2]], cp.1, "{name}");
        }
        let skull = preset_info("uCT-Skull").unwrap();
        assert_eq!(skull.gradient_opacity[2], (46.9644546508789, 0.1));
        assert_eq!(preset_info("CT-Lung").unwrap().opacity[..2], [(-1000.0, 0.0), (-600.0, 0.0)]);
    }
}
