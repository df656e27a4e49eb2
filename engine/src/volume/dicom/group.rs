//! Series: the images of a scan grouped by Series Instance UID, listed in a
//! fixed order (Series Number, then description, then UID) so that
//! `series = N` always means the same one, and the choice among them. In
//! the chosen series, localizers and other images whose orientation or
//! size differ from the series' own are left out and counted.

use std::path::Path;

use super::image::Image;
use super::scan::Scan;
use crate::volume::error::VolumeError;

/// Which series a scene or `loupe info --series` asks for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SeriesPick {
    /// Series Instance UID.
    Uid(String),
    /// Its number in `loupe info`'s listing, from 1.
    Number(usize),
}

/// A series as `loupe info` lists it.
#[derive(Clone, Debug)]
pub struct SeriesSummary {
    /// Its number in the listing, from 1 (what `series = N` takes).
    pub number: usize,
    pub uid: String,
    pub series_number: Option<i64>,
    pub modality: String,
    pub description: String,
    pub rows: u32,
    pub cols: u32,
    pub images: usize,
}

impl std::fmt::Display for SeriesSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:>3}. {:<4} {:<32} {} x {}, {} image(s), Series Number {}, UID {}",
            self.number,
            if self.modality.is_empty() { "?" } else { &self.modality },
            format!("\"{}\"", self.description),
            self.cols,
            self.rows,
            self.images,
            self.series_number.map(|n| n.to_string()).unwrap_or_else(|| "-".into()),
            self.uid
        )
    }
}

/// The scan's series in listing order (sorts `scan.series` in place).
pub(super) fn list(scan: &mut Scan) -> Vec<SeriesSummary> {
    let key = |s: &(String, Vec<Image>)| {
        let first = s.1.first();
        (
            first.and_then(|i| i.info.series_number).unwrap_or(i64::MAX),
            first.map(|i| i.info.series_description.clone()).unwrap_or_default(),
            s.0.clone(),
        )
    };
    scan.series.sort_by_key(key);
    scan.series
        .iter()
        .enumerate()
        .map(|(n, (uid, images))| {
            let first = images.first();
            SeriesSummary {
                number: n + 1,
                uid: uid.clone(),
                series_number: first.and_then(|i| i.info.series_number),
                modality: first.map(|i| i.info.modality.clone()).unwrap_or_default(),
                description: first.map(|i| i.info.series_description.clone()).unwrap_or_default(),
                rows: first.map_or(0, |i| i.rows),
                cols: first.map_or(0, |i| i.cols),
                images: images.len(),
            }
        })
        .collect()
}

fn listing(list: &[SeriesSummary]) -> String {
    list.iter().map(|s| format!("\n  {s}")).collect()
}

/// The index (in `list`) of the series to load.
pub(super) fn choose(
    path: &Path,
    scan: &Scan,
    list: &[SeriesSummary],
    pick: Option<&SeriesPick>,
) -> Result<usize, VolumeError> {
    let found = match pick {
        Some(SeriesPick::Uid(uid)) => list.iter().position(|s| &s.uid == uid),
        Some(SeriesPick::Number(n)) => (1..=list.len()).contains(n).then(|| n - 1),
        None if list.len() == 1 => Some(0),
        None => scan.named_series.as_ref().and_then(|uid| list.iter().position(|s| &s.uid == uid)),
    };
    found.ok_or_else(|| {
        let (expected, what) = match pick {
            Some(SeriesPick::Uid(u)) => ("the UID of one of its series".to_string(), format!("\"{u}\"")),
            Some(SeriesPick::Number(n)) => (format!("a series number in 1..={}", list.len()), n.to_string()),
            None => ("one series, or `series = \"UID\"` or `series = N` to pick one".to_string(), "several".into()),
        };
        VolumeError::bad_value(path, "series", format!("{expected}; the series are:{}", listing(list)), what)
    })
}

/// Rows, columns and rounded orientation cosines.
type ShapeKey = (u32, u32, Option<[i64; 6]>);

/// Orientation and size, rounded so that cosines written with a few
/// decimals compare equal.
fn shape_key(i: &Image) -> ShapeKey {
    let o = i.orientation.map(|[r, c]| {
        let q = |x: f64| (x * 1e3).round() as i64;
        [q(r.x), q(r.y), q(r.z), q(c.x), q(c.y), q(c.z)]
    });
    (i.rows, i.cols, o)
}

/// Keeps the images that share the series' orientation and size (the most
/// common among those not marked LOCALIZER); returns them and how many
/// were left out.
pub(super) fn keep_volume_images(images: Vec<Image>) -> (Vec<Image>, usize) {
    let total = images.len();
    let candidates: Vec<&Image> = {
        let plain: Vec<&Image> = images.iter().filter(|i| !i.localizer).collect();
        if plain.is_empty() {
            images.iter().collect()
        } else {
            plain
        }
    };
    let mut counts: Vec<(ShapeKey, usize)> = Vec::new();
    for i in &candidates {
        let k = shape_key(i);
        match counts.iter_mut().find(|(key, _)| *key == k) {
            Some((_, n)) => *n += 1,
            None => counts.push((k, 1)),
        }
    }
    let best = counts.iter().max_by_key(|(_, n)| *n).map(|(k, _)| *k);
    let all_localizers = candidates.len() == total && images.iter().all(|i| i.localizer);
    let kept: Vec<Image> =
        images.into_iter().filter(|i| (all_localizers || !i.localizer) && Some(shape_key(i)) == best).collect();
    let left_out = total - kept.len();
    (kept, left_out)
}
