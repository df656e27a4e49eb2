//! Finding the files of a study: what a `path` names (a folder, a DICOMDIR
//! or one file of a series), which files are DICOM images, and their
//! headers, read in parallel without the pixel data. A DICOMDIR's file
//! references go through [`LoadOptions::data_path`], the rule every
//! format's data-file fields follow: inside its folder unless the command
//! line allows otherwise.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_object::OpenFileOptions;

use super::attrs::{self as a, Reader};
use super::image::{self, Image};
use super::lengths;
use super::par;
use crate::volume::error::VolumeError;
use crate::volume::LoadOptions;

/// Deepest folder nesting searched below the folder named (scanners and
/// PACS exports nest patient/study/series folders a few levels deep).
const MAX_DEPTH: usize = 8;
/// Most files considered in one folder tree.
const MAX_FILES: usize = 200_000;

/// What a scan found.
pub(super) struct Scan {
    /// Images by Series Instance UID, in the order files were found.
    pub series: Vec<(String, Vec<Image>)>,
    /// Per series, the first header error met in one of its files: such a
    /// series can only be listed, and loading it reports the error.
    pub errors: HashMap<String, VolumeError>,
    /// Files that are not DICOM images (other files, reports, DICOMDIR).
    pub skipped: usize,
    /// The series of the one file named, if a file was named.
    pub named_series: Option<String>,
}

/// A DICOM file has "DICM" after a 128-byte preamble (PS3.10 7.1).
fn is_dicom_file(path: &Path) -> bool {
    let mut head = [0u8; 132];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok() && &head[128..] == b"DICM"
}

pub(super) fn is_dicomdir(path: &Path) -> bool {
    path.file_name().is_some_and(|n| n.eq_ignore_ascii_case("DICOMDIR"))
}

/// Whether `path` is something the DICOM loader reads: a folder, a
/// DICOMDIR, a `.dcm` file or any file with the DICOM preamble.
pub fn is_dicom(path: &Path) -> bool {
    if path.is_dir() || is_dicomdir(path) {
        return true;
    }
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    name.ends_with(".dcm") || name.ends_with(".dicom") || is_dicom_file(path)
}

fn walk(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<(), VolumeError> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| VolumeError::io(dir, e))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
        .collect();
    entries.sort();
    for p in entries {
        if out.len() >= MAX_FILES {
            return Err(VolumeError::bad_value(
                dir,
                "path",
                format!("a folder tree of at most {MAX_FILES} files"),
                "more files",
            ));
        }
        if p.is_dir() {
            if depth < MAX_DEPTH {
                walk(&p, depth + 1, out)?;
            }
        } else if p.is_file() {
            out.push(p);
        }
    }
    Ok(())
}

/// The files a DICOMDIR references, each confined by `load`.
fn dicomdir_files(path: &Path, load: &LoadOptions) -> Result<Vec<PathBuf>, VolumeError> {
    let unreadable = |why: String| VolumeError::bad_value(path, "DICOMDIR", "a readable DICOM directory", why);
    lengths::check(path)?;
    let obj = par::no_panic(|| OpenFileOptions::new().open_file(path))
        .map_err(unreadable)?
        .map_err(|e| unreadable(e.to_string()))?;
    let r = Reader::new(path, &obj);
    let field = a::REFERENCED_FILE_ID.to_string();
    let mut out = Vec::new();
    for item in r.items(a::DIRECTORY_RECORDS) {
        let Some(e) = item.get(tags::REFERENCED_FILE_ID) else { continue };
        let parts = e.to_multi_str().map_err(|_| VolumeError::bad_value(path, &field, "text", "unreadable"))?;
        // Components are separated by backslashes (PS3.10 8.5); a component
        // holding a separator of its own is read as the path it spells.
        let name = parts.iter().map(|p| p.trim()).collect::<Vec<_>>().join("/");
        let full = load.data_path(path, &field, &name)?;
        if !full.is_file() {
            return Err(VolumeError::bad_value(path, &field, "a file that exists", parts.join("\\")));
        }
        out.push(full);
    }
    if out.is_empty() {
        return Err(VolumeError::bad_value(
            path,
            &a::DIRECTORY_RECORDS.to_string(),
            "records naming image files",
            "none",
        ));
    }
    Ok(out)
}

/// The images a file's header describes; `None` for a file that is not a
/// DICOM image (no preamble, or no Rows: a report, a DICOMDIR).
pub(super) fn read_header(path: &Path) -> Result<Option<Vec<Image>>, VolumeError> {
    if !is_dicom_file(path) {
        return Ok(None);
    }
    let unreadable = |why: String| VolumeError::bad_value(path, "header", "a readable DICOM file", why);
    lengths::check(path)?;
    let obj = par::no_panic(|| OpenFileOptions::new().read_until(tags::PIXEL_DATA).open_file(path))
        .map_err(unreadable)?
        .map_err(|e| unreadable(e.to_string()))?;
    if obj.get(tags::ROWS).is_none() {
        return Ok(None);
    }
    let syntax = obj.meta().transfer_syntax().trim_end_matches(['\0', ' ']).to_string();
    image::images_of(path, &obj, &syntax).map(Some)
}

/// Reads what `path` names. A single file brings in the other files of
/// its folder, so that naming one slice opens its series.
pub(super) fn scan(path: &Path, load: &LoadOptions) -> Result<Scan, VolumeError> {
    let (files, named) = if path.is_dir() {
        let mut files = Vec::new();
        walk(path, 0, &mut files)?;
        (files, None)
    } else if is_dicomdir(path) {
        (dicomdir_files(path, load)?, None)
    } else {
        if !path.is_file() {
            return Err(VolumeError::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")));
        }
        let named = read_header(path)?.ok_or_else(|| {
            VolumeError::bad_value(path, "header", "a DICOM image (preamble, DICM and Rows)", "another file")
        })?;
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| VolumeError::io(dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file() && p.file_name() != path.file_name())
            .collect();
        files.sort();
        files.insert(0, path.to_path_buf());
        (files, Some(named[0].info.series_uid.clone()))
    };
    let headers = par::map(&files, "reading DICOM headers", |p| read_header(p));
    let mut scan = Scan { series: Vec::new(), errors: HashMap::new(), skipped: 0, named_series: named };
    let mut index: HashMap<String, usize> = HashMap::new();
    for (file, h) in files.iter().zip(headers) {
        match h {
            Ok(None) => scan.skipped += 1,
            Ok(Some(images)) => {
                let uid = images[0].info.series_uid.clone();
                let i = *index.entry(uid.clone()).or_insert_with(|| {
                    scan.series.push((uid, Vec::new()));
                    scan.series.len() - 1
                });
                scan.series[i].1.extend(images);
            }
            // A file whose header is bad still tells its series, if it can.
            Err(e) => match series_of(file) {
                Some(uid) => {
                    scan.errors.entry(uid.clone()).or_insert(e);
                    if !index.contains_key(&uid) {
                        index.insert(uid.clone(), scan.series.len());
                        scan.series.push((uid, Vec::new()));
                    }
                }
                None => return Err(e),
            },
        }
    }
    if scan.series.is_empty() {
        return Err(VolumeError::bad_value(
            path,
            "path",
            "a folder, DICOMDIR or file holding DICOM images",
            format!("no DICOM images ({} other files)", scan.skipped),
        ));
    }
    Ok(scan)
}

fn series_of(path: &Path) -> Option<String> {
    lengths::check(path).ok()?;
    let obj = par::no_panic(|| OpenFileOptions::new().read_until(tags::PIXEL_DATA).open_file(path)).ok()?.ok()?;
    let uid = obj.get(tags::SERIES_INSTANCE_UID)?.to_str().ok()?.trim_end_matches(['\0', ' ']).to_string();
    (!uid.is_empty()).then_some(uid)
}
