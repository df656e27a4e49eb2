//! 3D Slicer's volume rendering presets, by name: transfer functions and
//! shading that users of Slicer already know.
//!
//! The numbers are 3D Slicer's, from the `VolumeProperty` entries of
//! `Modules/Loadable/VolumeRendering/Resources/presets.xml` with the same
//! names (`scalarOpacity`, `colorTransfer`, `shade`, `ambient`, `diffuse`,
//! `specular`, `specularPower`). Slicer's gradient opacity in these presets
//! is constant 1 and is not modelled; its interpolation is linear, as here.

use super::quality::Shading;
use super::transfer::{ColorPoint, OpacityPoint, TransferFunction};

/// One preset: control points over the physical value (Hounsfield units for
/// the CT presets), and Slicer's shading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset {
    pub name: &'static str,
    /// (value, opacity per opacity unit).
    pub opacity: &'static [(f64, f64)],
    /// (value, linear RGB).
    pub color: &'static [(f64, [f64; 3])],
    /// Whether Slicer turns shading on for this preset.
    pub shade: bool,
    /// Slicer's lighting coefficients (used when shading is on).
    pub shading: Shading,
}

/// The presets Loupe knows, in the order error messages list them.
pub const PRESET_NAMES: [&str; 3] = ["CT-Bone", "CT-Soft-Tissue", "MR-Default"];

const PRESETS: [Preset; 3] = [
    Preset {
        name: "CT-Bone",
        opacity: &[(-3024.0, 0.0), (-16.4458, 0.0), (641.385, 0.715686), (3071.0, 0.705882)],
        color: &[
            (-3024.0, [0.0, 0.0, 0.0]),
            (-16.4458, [0.729412, 0.254902, 0.301961]),
            (641.385, [0.905882, 0.815686, 0.552941]),
            (3071.0, [1.0, 1.0, 1.0]),
        ],
        shade: true,
        shading: Shading { ambient: 0.1, diffuse: 0.9, specular: 0.2, shininess: 10.0 },
    },
    Preset {
        name: "CT-Soft-Tissue",
        opacity: &[(-2048.0, 0.0), (-167.01, 0.0), (-160.0, 1.0), (240.0, 1.0), (3661.0, 1.0)],
        color: &[
            (-2048.0, [0.0, 0.0, 0.0]),
            (-167.01, [0.0, 0.0, 0.0]),
            (-160.0, [0.0556356, 0.0556356, 0.0556356]),
            (240.0, [1.0, 1.0, 1.0]),
            (3661.0, [1.0, 1.0, 1.0]),
        ],
        shade: false,
        shading: Shading { ambient: 0.2, diffuse: 1.0, specular: 0.0, shininess: 1.0 },
    },
    Preset {
        name: "MR-Default",
        opacity: &[(0.0, 0.0), (20.0, 0.0), (40.0, 0.15), (120.0, 0.3), (220.0, 0.375), (1024.0, 0.5)],
        color: &[
            (0.0, [0.0, 0.0, 0.0]),
            (20.0, [0.168627, 0.0, 0.0]),
            (40.0, [0.403922, 0.145098, 0.0784314]),
            (120.0, [0.780392, 0.607843, 0.380392]),
            (220.0, [0.847059, 0.835294, 0.788235]),
            (1024.0, [1.0, 1.0, 1.0]),
        ],
        shade: true,
        shading: Shading { ambient: 0.2, diffuse: 1.0, specular: 0.0, shininess: 1.0 },
    },
];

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
}
