//! A guard run before dicom-rs opens a file: dicom-rs allocates a value's
//! declared length before reading it, so one corrupt length (up to 4 GiB)
//! costs that much memory, on every thread reading headers. This walks the
//! element headers only (tag, VR, length; no values read), entering
//! sequences and items, and refuses a declared length past the file's end.
//! A deflated data set is inflated twice, streaming (its size, then its
//! headers), never held whole. Reads only the file it is given.

use std::io::{BufReader, Read, Seek};

use flate2::read::DeflateDecoder;
use std::path::Path;

use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry, VirtualVr};
use dicom_core::{Tag, VR};
use dicom_dictionary_std::StandardDataDictionary;

use crate::volume::error::VolumeError;

const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
const EXPLICIT_BE: &str = "1.2.840.10008.1.2.2";
const DEFLATED: [&str; 2] = ["1.2.840.10008.1.2.1.99", "1.2.840.10008.1.2.8.1"];
const UNDEFINED: u32 = u32::MAX;

/// Refuses a file one of whose elements declares more bytes than follow it.
pub(super) fn check(path: &Path) -> Result<(), VolumeError> {
    let file = std::fs::File::open(path).map_err(|e| VolumeError::io(path, e))?;
    let size = file.metadata().map_err(|e| VolumeError::io(path, e))?.len();
    let mut w = Walker { r: BufReader::new(file), pos: 0, size };
    let meta = w.meta(path)?;
    let deflated = DEFLATED.contains(&meta.as_str());
    let (explicit, big) = match meta.as_str() {
        IMPLICIT_LE => (false, false),
        EXPLICIT_BE => (true, true),
        _ => (true, false),
    };
    if !deflated {
        return w.data_set(explicit, big, false).map_err(|e| bad(path, e));
    }
    let start = w.pos;
    let inflated = inflate(&mut w.r, start)
        .and_then(|mut d| std::io::copy(&mut d, &mut std::io::sink()))
        .map_err(|e| bad(path, format!("a deflated data set that inflates ({e})")))?;
    let mut d = inflate(&mut w.r, start).map_err(|e| VolumeError::io(path, e))?;
    Walker { r: &mut d, pos: 0, size: inflated }.data_set(explicit, big, false).map_err(|e| bad(path, e))
}

fn inflate(
    r: &mut BufReader<std::fs::File>,
    start: u64,
) -> std::io::Result<DeflateDecoder<&mut BufReader<std::fs::File>>> {
    r.seek(std::io::SeekFrom::Start(start))?;
    Ok(DeflateDecoder::new(r))
}

fn bad(path: &Path, why: String) -> VolumeError {
    VolumeError::bad_value(path, "header", "element lengths within the file", why)
}

/// Whether an explicit VR has the long form (2 reserved bytes and a
/// 32-bit length); an unknown VR is read as UN, as dicom-rs reads it.
fn is_long(vr: Option<[u8; 2]>) -> bool {
    use VR::*;
    vr.is_some_and(|v| {
        matches!(VR::from_binary(v).unwrap_or(UN), OB | OD | OF | OL | OV | OW | SQ | SV | UC | UN | UR | UT | UV)
    })
}

/// Item, item delimiter, sequence delimiter: what opens and closes items.
/// Every tag of group FFFE has a header without a VR, though (dicom-rs
/// reads any as tag and 32-bit length), see [`Walker::header`].
fn is_item(tag: Tag) -> bool {
    tag.0 == 0xfffe && matches!(tag.1, 0xe000 | 0xe00d | 0xe0dd)
}

struct Walker<R> {
    r: R,
    pos: u64,
    size: u64,
}

impl Walker<BufReader<std::fs::File>> {
    /// Walks the preamble and the meta group (explicit VR little endian),
    /// leaving the walker at the data set; the transfer syntax it names.
    fn meta(&mut self, path: &Path) -> Result<String, VolumeError> {
        let w = self;
        let mut head = [0u8; 132];
        if w.r.read_exact(&mut head).is_ok() && &head[128..] == b"DICM" {
            w.pos = 132;
        } else {
            w.r.rewind().map_err(|e| VolumeError::io(path, e))?;
        }
        let mut syntax = String::new();
        while let Some((tag, vr, len)) = w.header(false, false) {
            if tag.0 != 0x0002 {
                // The first data-set element was read as explicit little endian.
                let back = if is_long(vr) { 12 } else { 8 };
                w.r.seek(std::io::SeekFrom::Start(w.pos - back)).map_err(|e| VolumeError::io(path, e))?;
                w.pos -= back;
                break;
            }
            if len == UNDEFINED {
                return Err(bad(path, format!("an undefined length in the meta group, at byte {}", w.pos)));
            }
            w.within(tag, len).map_err(|e| bad(path, e))?;
            if tag == Tag(0x0002, 0x0000) && len == 4 {
                // dicom-rs reads the meta group whole, as long as this says.
                let group = u32::from_le_bytes(w.bytes::<4>().ok_or_else(|| bad(path, "a cut meta group".into()))?);
                w.within(tag, group).map_err(|e| bad(path, format!("{e} (the meta group's length)")))?;
            } else if tag == Tag(0x0002, 0x0010) && len <= 64 {
                let mut b = vec![0u8; len as usize];
                w.r.read_exact(&mut b).map_err(|e| VolumeError::io(path, e))?;
                w.pos += len as u64;
                syntax = String::from_utf8_lossy(&b).trim_end_matches(['\0', ' ']).to_string();
            } else {
                w.skip(len).map_err(|e| bad(path, e))?;
            }
        }
        Ok(syntax)
    }
}

impl<R: Read> Walker<R> {
    fn bytes<const N: usize>(&mut self) -> Option<[u8; N]> {
        let mut b = [0u8; N];
        self.r.read_exact(&mut b).ok()?;
        self.pos += N as u64;
        Some(b)
    }

    /// The next element's tag, explicit VR and length; `None` at the end,
    /// or where a header is cut short (left to dicom-rs: no length to trust).
    fn header(&mut self, implicit: bool, big: bool) -> Option<(Tag, Option<[u8; 2]>, u32)> {
        let u16_of = |b: [u8; 2]| if big { u16::from_be_bytes(b) } else { u16::from_le_bytes(b) };
        let u32_of = |b: [u8; 4]| if big { u32::from_be_bytes(b) } else { u32::from_le_bytes(b) };
        let t = self.bytes::<4>()?;
        let tag = Tag(u16_of([t[0], t[1]]), u16_of([t[2], t[3]]));
        // As dicom-rs decodes it: a mutated (FFFE,000D) read with a VR
        // here would hide the 32-bit length dicom-rs then allocates.
        if implicit || tag.0 == 0xfffe {
            let len = self.bytes::<4>()?;
            return Some((tag, None, u32_of(len)));
        }
        let vr = self.bytes::<2>()?;
        let len = if is_long(Some(vr)) {
            let b = self.bytes::<6>()?;
            u32_of([b[2], b[3], b[4], b[5]])
        } else {
            u16_of(self.bytes::<2>()?) as u32
        };
        Some((tag, Some(vr), len))
    }

    fn within(&self, tag: Tag, len: u32) -> Result<(), String> {
        match self.size.checked_sub(self.pos) {
            Some(left) if len == UNDEFINED || len as u64 <= left => Ok(()),
            left => Err(format!(
                "element ({:04X},{:04X}) at byte {} declares {len} bytes, {} remain",
                tag.0,
                tag.1,
                self.pos,
                left.unwrap_or(0)
            )),
        }
    }

    fn skip(&mut self, len: u32) -> Result<(), String> {
        let read =
            std::io::copy(&mut (&mut self.r).take(len as u64), &mut std::io::sink()).map_err(|e| e.to_string())?;
        if read < len as u64 {
            return Err(format!("a value cut short at byte {}", self.pos + read));
        }
        self.pos += len as u64;
        Ok(())
    }

    /// Walks a data set flat: sequences and items are entered, not skipped,
    /// so every nested length is checked too; the items of encapsulated
    /// pixel data hold fragments, which are skipped. An undefined-length UN
    /// holds an implicit-VR sequence (PS3.5 6.2.2): walked as such to its
    /// delimiter, `nested`.
    fn data_set(&mut self, explicit: bool, big: bool, nested: bool) -> Result<(), String> {
        let (mut fragments, mut depth) = (false, 0usize);
        while let Some((tag, vr, len)) = self.header(!explicit, big) {
            if tag == Tag(0xfffe, 0xe0dd) {
                if fragments {
                    fragments = false;
                } else if depth == 0 && nested {
                    return Ok(());
                } else {
                    depth = depth.saturating_sub(1);
                }
                continue;
            }
            let item = is_item(tag);
            if tag.0 == 0xfffe && !item {
                // dicom-rs reads one with no VR, and a mutated delimiter's
                // next bytes as a length of gigabytes: none is valid DICOM.
                return Err(format!(
                    "element ({:04X},{:04X}) at byte {}: group FFFE holds only items and delimiters",
                    tag.0, tag.1, self.pos
                ));
            }
            let sequence = item
                || vr == Some(*b"SQ")
                || (vr.is_none()
                    && StandardDataDictionary.by_tag(tag).is_some_and(|e| matches!(e.vr(), VirtualVr::Exact(VR::SQ))));
            if len == UNDEFINED && !item {
                match vr {
                    Some(v) if explicit && VR::from_binary(v).unwrap_or(VR::UN) == VR::UN => {
                        self.data_set(false, false, true)?
                    }
                    _ if sequence || (vr.is_none() && tag != Tag(0x7fe0, 0x0010)) => depth += 1,
                    _ => fragments = true,
                }
                continue;
            }
            if len == UNDEFINED || (sequence && !(item && fragments)) {
                continue;
            }
            self.within(tag, len)?;
            if let Some(size) = vr.and_then(value_size) {
                // dicom-rs reads len / size values, so a remainder puts it
                // out of step with this walk, onto a length of gigabytes.
                if len % size != 0 {
                    return Err(format!(
                        "element ({:04X},{:04X}) at byte {}: {len} bytes is no whole number of {}-byte {} values",
                        tag.0,
                        tag.1,
                        self.pos,
                        size,
                        String::from_utf8_lossy(&vr.unwrap_or_default())
                    ));
                }
            }
            self.skip(len)?;
        }
        Ok(())
    }
}

/// The size of one value of a binary numeric VR; `None` for the others.
fn value_size(vr: [u8; 2]) -> Option<u32> {
    match &vr {
        b"US" | b"SS" => Some(2),
        b"UL" | b"SL" | b"FL" | b"AT" => Some(4),
        b"FD" | b"SV" | b"UV" => Some(8),
        _ => None,
    }
}
