//! What a caller allows a loader: whether a header's data-file field may
//! reach outside the header's folder, and how many bytes of voxel data a
//! header may declare. Every loader that follows a file name written inside
//! another file (NRRD `data file`, raw+JSON `data`, MetaImage
//! `ElementDataFile`, a DICOMDIR's references) resolves it with
//! [`LoadOptions::data_path`], so the rule is written once.
//!
//! The rule is lexical: an absolute name, a drive or root prefix, or `..`
//! that climbs above the folder is outside; `a/../b` stays inside. Links are
//! not followed here: a link inside the folder is the folder owner's choice.

use std::path::{Component, Path, PathBuf};

use super::error::{path_str, VolumeError};

/// How a load may reach beyond the file it was given. The default is the
/// safe one: data files only inside the header's folder, sizes limited by
/// the format limits alone.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// A data-file field may be absolute or climb out of the header's
    /// folder (`loupe … --allow-outside-data`; never in the kiosk).
    pub allow_outside_data: bool,
    /// Most bytes of decoded voxel data a header may declare (`None`: only
    /// the format limits, 2^31 voxels). The fuzzer sets it, so a case's
    /// memory stays bounded whatever a mutated header declares.
    pub max_voxel_bytes: Option<u64>,
}

impl LoadOptions {
    /// Options that also allow data files outside the header's folder.
    pub fn allowing_outside_data(allow: bool) -> Self {
        LoadOptions { allow_outside_data: allow, ..LoadOptions::default() }
    }

    /// The path of the data file `name` that the header at `header` names in
    /// `field`, refused when it lies outside the header's folder and that is
    /// not allowed.
    pub fn data_path(&self, header: &Path, field: &str, name: &str) -> Result<PathBuf, VolumeError> {
        let folder = header.parent().unwrap_or(Path::new(""));
        if name.is_empty() {
            return Err(VolumeError::bad_value(header, field, "a file name", "an empty name"));
        }
        if !self.allow_outside_data && !stays_inside(Path::new(name)) {
            return Err(VolumeError::OutsideFolder {
                path: path_str(header),
                field: field.to_string(),
                found: name.to_string(),
            });
        }
        Ok(folder.join(name))
    }

    /// Refuses a declared voxel-data size over [`Self::max_voxel_bytes`].
    pub fn check_declared(&self, path: &Path, field: &str, bytes: u64) -> Result<(), VolumeError> {
        match self.max_voxel_bytes {
            Some(max) if bytes > max => Err(VolumeError::bad_value(
                path,
                field,
                format!("at most {max} bytes of voxel data (this load's limit)"),
                format!("{bytes} bytes"),
            )),
            _ => Ok(()),
        }
    }
}

/// Whether a relative name stays inside its folder, read lexically.
fn stays_inside(name: &Path) -> bool {
    let mut depth = 0usize;
    for c in name.components() {
        match c {
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::ParentDir => match depth.checked_sub(1) {
                Some(d) => depth = d,
                None => return false,
            },
            Component::RootDir | Component::Prefix(_) => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_inside_the_folder_pass_and_others_are_refused() {
        let strict = LoadOptions::default();
        let h = Path::new("/data/scan/head.nhdr");
        for ok in ["head.raw", "./head.raw", "slices/s1.raw", "slices/../head.raw", "a/b/../../c.raw"] {
            assert_eq!(strict.data_path(h, "data file", ok).unwrap(), Path::new("/data/scan").join(ok), "{ok}");
        }
        for bad in ["/etc/passwd", "../head.raw", "a/../../b.raw", "./../x", "slices/../../x"] {
            let e = strict.data_path(h, "data file", bad).unwrap_err().to_string();
            assert!(e.contains("/data/scan/head.nhdr") && e.contains("`data file`") && e.contains(bad), "{e}");
            assert!(e.contains("--allow-outside-data"), "{e}");
            let allowed = LoadOptions::allowing_outside_data(true).data_path(h, "data file", bad).unwrap();
            assert_eq!(allowed, Path::new("/data/scan").join(bad));
        }
        assert!(strict.data_path(h, "data", "").unwrap_err().to_string().contains("a file name"));
    }

    #[test]
    fn declared_sizes_over_the_limit_are_refused() {
        let o = LoadOptions { max_voxel_bytes: Some(100), ..LoadOptions::default() };
        assert!(o.check_declared(Path::new("x.mha"), "DimSize", 100).is_ok());
        let e = o.check_declared(Path::new("x.mha"), "DimSize", 101).unwrap_err().to_string();
        assert!(e.contains("x.mha") && e.contains("`DimSize`") && e.contains("101 bytes"), "{e}");
        assert!(LoadOptions::default().check_declared(Path::new("x"), "f", u64::MAX).is_ok());
    }
}
