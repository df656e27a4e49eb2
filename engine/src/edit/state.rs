//! The saved editing state: for each selection, its id, its mode, which
//! original mesh it was made for (vertex count and [`mesh_hash`]), and its
//! deformable mesh's current positions, exact to the bit. README.md (Editing)
//! gives the file layout byte by byte.
//!
//! The file is written atomically (a temporary file in the same folder,
//! fsync, rename, fsync of the folder), so a failed save leaves the old file
//! as it was. A load checks the magic, the version, the layout and the
//! CRC32 before it looks at the contents, and then that each selection was
//! made for the mesh it is loaded onto; a file that fails any check is
//! refused whole, with nothing changed.

use std::fs;
use std::io;
use std::path::Path;

use super::EditMode;

/// The first 8 bytes of every state file.
pub const MAGIC: [u8; 8] = *b"LOUPEST1";
/// The layout this build writes and reads.
pub const VERSION: u32 = 1;

/// Magic, version, selection count.
const FILE_HEADER: usize = 16;
/// Per selection: id, mode, encoding, reserved, vertex count, entry count, mesh hash.
const SELECTION_HEADER: usize = 24;
const CHECKSUM: usize = 4;
const DENSE_ENTRY: usize = 12;
const SPARSE_ENTRY: usize = 16;
const ENCODING_DENSE: u8 = 0;
const ENCODING_SPARSE: u8 = 1;

#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("{file}: cannot read the state file: {source}")]
    Read {
        file: String,
        #[source]
        source: io::Error,
    },

    #[error("{file}: cannot write the state file (any file there before is unchanged): {source}")]
    Write {
        file: String,
        #[source]
        source: io::Error,
    },

    #[error("{file}: not a Loupe state file: expected the magic \"LOUPEST1\" at byte 0, found {found}")]
    BadMagic { file: String, found: String },

    #[error("{file}: unsupported state file version {found}; expected version {supported}")]
    UnsupportedVersion { file: String, found: u32, supported: u32 },

    #[error("{file}: truncated at byte {at}: {what} ends at byte {needed}")]
    Truncated { file: String, at: u64, what: String, needed: u64 },

    #[error(
        "{file}: checksum mismatch: the CRC32 stored at byte {at} is {stored:#010x}, the bytes before it \
         give {computed:#010x}; the file is corrupted"
    )]
    Checksum { file: String, at: u64, stored: u32, computed: u32 },

    #[error("{file}: byte {at}: {field}: expected {expected}, found {found}")]
    Invalid { file: String, at: u64, field: String, expected: String, found: String },

    #[error("{file}: selection {id} was made for another mesh: expected {expected}, found {found}")]
    WrongMesh { file: String, id: u32, expected: String, found: String },

    #[error("{file}: selections: expected {expected}, found {found}")]
    Selections { file: String, expected: String, found: String },

    /// A state made or expanded in memory with inconsistent data.
    #[error("selection {id}: {field}: expected {expected}, found {found}")]
    Selection { id: u32, field: String, expected: String, found: String },
}

/// 64-bit FNV-1a of an original mesh: vertex and index counts, then every
/// position's f32 bits and every index, all little-endian. It tells a state
/// file which mesh it was made for; it is not a cryptographic hash.
pub fn mesh_hash(positions: &[[f32; 3]], indices: &[u32]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h = OFFSET;
    let mut feed = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ b as u64).wrapping_mul(PRIME);
        }
    };
    feed(&(positions.len() as u64).to_le_bytes());
    feed(&(indices.len() as u64).to_le_bytes());
    for p in positions {
        for c in p {
            feed(&c.to_le_bytes());
        }
    }
    for i in indices {
        feed(&i.to_le_bytes());
    }
    h
}

/// How a selection's current positions are kept, whichever is smaller.
#[derive(Clone, Debug, PartialEq)]
pub enum Deformation {
    /// Every vertex's position, 12 bytes each.
    Dense(Vec<[f32; 3]>),
    /// Only the vertices whose position differs (bitwise) from the original
    /// mesh: (index, position), indices increasing, 16 bytes each.
    Sparse(Vec<(u32, [f32; 3])>),
}

/// What a load checks a selection against: the mesh it is loaded onto.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExpectedSelection {
    pub id: u32,
    pub vertex_count: u32,
    pub mesh_hash: u64,
}

impl From<(u32, u32, u64)> for ExpectedSelection {
    fn from((id, vertex_count, mesh_hash): (u32, u32, u64)) -> Self {
        ExpectedSelection { id, vertex_count, mesh_hash }
    }
}

/// One selection's saved state. Its invariants (sizes, increasing in-range
/// indices, finite positions) hold by construction, so what is saved loads.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionState {
    id: u32,
    mode: EditMode,
    vertex_count: u32,
    mesh_hash: u64,
    deformation: Deformation,
}

fn selection_error(id: u32, field: &str, expected: impl Into<String>, found: impl ToString) -> StateError {
    StateError::Selection { id, field: field.to_string(), expected: expected.into(), found: found.to_string() }
}

fn same_bits(a: &[f32; 3], b: &[f32; 3]) -> bool {
    a.map(f32::to_bits) == b.map(f32::to_bits)
}

impl SelectionState {
    /// The state of a selection whose original mesh is `original_positions`
    /// + `original_indices` and whose deformable mesh now holds `current`.
    pub fn capture(
        id: u32,
        mode: EditMode,
        original_positions: &[[f32; 3]],
        original_indices: &[u32],
        current: &[[f32; 3]],
    ) -> Result<SelectionState, StateError> {
        let hash = mesh_hash(original_positions, original_indices);
        SelectionState::capture_with_hash(id, mode, hash, original_positions, current)
    }

    /// As [`capture`](Self::capture), with the original mesh's hash already
    /// known (it does not change between saves).
    pub fn capture_with_hash(
        id: u32,
        mode: EditMode,
        mesh_hash: u64,
        original_positions: &[[f32; 3]],
        current: &[[f32; 3]],
    ) -> Result<SelectionState, StateError> {
        if original_positions.len() != current.len() {
            return Err(selection_error(
                id,
                "current positions",
                format!("{} vertices, as the original mesh", original_positions.len()),
                format!("{} vertices", current.len()),
            ));
        }
        let vertex_count = u32::try_from(current.len())
            .map_err(|_| selection_error(id, "vertex count", "at most 2^32 - 1 vertices", current.len()))?;
        if let Some(i) = current.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(selection_error(id, &format!("vertex {i}"), "a finite position", format!("{:?}", current[i])));
        }
        let moved = original_positions.iter().zip(current).filter(|(o, c)| !same_bits(o, c)).count();
        let deformation = if moved * SPARSE_ENTRY < current.len() * DENSE_ENTRY {
            Deformation::Sparse(
                original_positions
                    .iter()
                    .zip(current)
                    .enumerate()
                    .filter(|(_, (o, c))| !same_bits(o, c))
                    .map(|(i, (_, c))| (i as u32, *c))
                    .collect(),
            )
        } else {
            Deformation::Dense(current.to_vec())
        };
        Ok(SelectionState { id, mode, vertex_count, mesh_hash, deformation })
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    pub fn mode(&self) -> EditMode {
        self.mode
    }

    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    pub fn mesh_hash(&self) -> u64 {
        self.mesh_hash
    }

    pub fn deformation(&self) -> &Deformation {
        &self.deformation
    }

    /// What a load of this selection expects of its mesh.
    pub fn expected(&self) -> ExpectedSelection {
        ExpectedSelection { id: self.id, vertex_count: self.vertex_count, mesh_hash: self.mesh_hash }
    }

    /// The deformable mesh's positions, built on the original mesh's.
    pub fn positions(&self, original_positions: &[[f32; 3]]) -> Result<Vec<[f32; 3]>, StateError> {
        let mut out = Vec::new();
        self.write_positions(original_positions, &mut out)?;
        Ok(out)
    }

    /// As [`positions`](Self::positions), into `out` (replacing what it held).
    pub fn write_positions(&self, original_positions: &[[f32; 3]], out: &mut Vec<[f32; 3]>) -> Result<(), StateError> {
        if original_positions.len() != self.vertex_count as usize {
            return Err(selection_error(
                self.id,
                "original positions",
                format!("{} vertices, as when the state was made", self.vertex_count),
                format!("{} vertices", original_positions.len()),
            ));
        }
        out.clear();
        match &self.deformation {
            Deformation::Dense(p) => out.extend_from_slice(p),
            Deformation::Sparse(moved) => {
                out.extend_from_slice(original_positions);
                for (i, p) in moved {
                    out[*i as usize] = *p;
                }
            }
        }
        Ok(())
    }

    /// Bytes this selection takes in the file: its header and payload.
    pub fn encoded_bytes(&self) -> usize {
        SELECTION_HEADER
            + match &self.deformation {
                Deformation::Dense(p) => p.len() * DENSE_ENTRY,
                Deformation::Sparse(m) => m.len() * SPARSE_ENTRY,
            }
    }
}

/// The editing state of all selections, in the order they are saved.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct State {
    selections: Vec<SelectionState>,
}

impl State {
    /// Refuses two selections with the same id.
    pub fn new(selections: Vec<SelectionState>) -> Result<State, StateError> {
        for (k, s) in selections.iter().enumerate() {
            if selections[..k].iter().any(|t| t.id == s.id) {
                return Err(selection_error(s.id, "id", "an id no other selection of the state has", "it twice"));
            }
        }
        Ok(State { selections })
    }

    pub fn selections(&self) -> &[SelectionState] {
        &self.selections
    }

    pub fn selection(&self, id: u32) -> Option<&SelectionState> {
        self.selections.iter().find(|s| s.id == id)
    }

    /// What loading this state expects of the meshes, for [`load_state`].
    pub fn expected(&self) -> Vec<ExpectedSelection> {
        self.selections.iter().map(SelectionState::expected).collect()
    }

    /// The file's size in bytes.
    pub fn encoded_bytes(&self) -> usize {
        FILE_HEADER + self.selections.iter().map(SelectionState::encoded_bytes).sum::<usize>() + CHECKSUM
    }

    /// The file's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(self.encoded_bytes());
        b.extend_from_slice(&MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&(self.selections.len() as u32).to_le_bytes());
        let push3 = |b: &mut Vec<u8>, p: &[f32; 3]| {
            for c in p {
                b.extend_from_slice(&c.to_le_bytes());
            }
        };
        for s in &self.selections {
            let (encoding, entries) = match &s.deformation {
                Deformation::Dense(p) => (ENCODING_DENSE, p.len()),
                Deformation::Sparse(m) => (ENCODING_SPARSE, m.len()),
            };
            b.extend_from_slice(&s.id.to_le_bytes());
            b.push(mode_byte(s.mode));
            b.push(encoding);
            b.extend_from_slice(&0u16.to_le_bytes());
            b.extend_from_slice(&s.vertex_count.to_le_bytes());
            b.extend_from_slice(&(entries as u32).to_le_bytes());
            b.extend_from_slice(&s.mesh_hash.to_le_bytes());
            match &s.deformation {
                Deformation::Dense(p) => p.iter().for_each(|p| push3(&mut b, p)),
                Deformation::Sparse(m) => {
                    for (i, p) in m {
                        b.extend_from_slice(&i.to_le_bytes());
                        push3(&mut b, p);
                    }
                }
            }
        }
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    /// Reads a state from the file's bytes; `file` names it in errors. Only
    /// the file's own consistency is checked here; [`load_state`] also
    /// checks the meshes.
    pub fn decode(bytes: &[u8], file: &str) -> Result<State, StateError> {
        decode(bytes, file)
    }
}

fn mode_byte(mode: EditMode) -> u8 {
    match mode {
        EditMode::Erase => 0,
        EditMode::Select => 1,
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn f32x3_at(b: &[u8], at: usize) -> [f32; 3] {
    [0, 4, 8].map(|o| f32::from_bits(u32_at(b, at + o)))
}

/// Where each selection's header starts, as far as the counts say.
enum Walk {
    /// The counts describe a file of `end` bytes (checksum included).
    Complete { end: usize, headers: Vec<usize> },
    /// The file ends before `what`, which ends at byte `needed`.
    Short { what: String, needed: u64 },
    /// An encoding byte the layout cannot follow.
    BadEncoding { at: usize, selection: usize, found: u8 },
}

fn walk(b: &[u8]) -> Walk {
    let len = b.len() as u64;
    if len < FILE_HEADER as u64 {
        return Walk::Short { what: "the selection count".into(), needed: FILE_HEADER as u64 };
    }
    let count = u32_at(b, 12);
    let mut headers = Vec::new();
    let mut pos = FILE_HEADER as u64;
    for k in 0..count as usize {
        let header_end = pos + SELECTION_HEADER as u64;
        if header_end > len {
            return Walk::Short { what: format!("selection {k}'s header"), needed: header_end };
        }
        let at = pos as usize;
        let encoding = b[at + 5];
        let entry = match encoding {
            ENCODING_DENSE => DENSE_ENTRY,
            ENCODING_SPARSE => SPARSE_ENTRY,
            found => return Walk::BadEncoding { at: at + 5, selection: k, found },
        };
        let payload_end = header_end + u32_at(b, at + 12) as u64 * entry as u64;
        if payload_end > len {
            return Walk::Short { what: format!("selection {k}'s positions"), needed: payload_end };
        }
        headers.push(at);
        pos = payload_end;
    }
    let end = pos + CHECKSUM as u64;
    if end > len {
        return Walk::Short { what: "the checksum".into(), needed: end };
    }
    Walk::Complete { end: end as usize, headers }
}

fn decode(b: &[u8], file: &str) -> Result<State, StateError> {
    let len = b.len();
    let invalid = |at: usize, field: &str, expected: &str, found: String| StateError::Invalid {
        file: file.to_string(),
        at: at as u64,
        field: field.to_string(),
        expected: expected.to_string(),
        found,
    };
    let truncated = |what: &str, needed: u64| StateError::Truncated {
        file: file.into(),
        at: len as u64,
        what: what.into(),
        needed,
    };

    let magic_len = len.min(MAGIC.len());
    if b[..magic_len] != MAGIC[..magic_len] {
        let found = b[..magic_len].escape_ascii().to_string();
        return Err(StateError::BadMagic { file: file.into(), found: format!("\"{found}\"") });
    }
    if len < 12 {
        return Err(truncated(if len < 8 { "the magic" } else { "the version" }, if len < 8 { 8 } else { 12 }));
    }
    let version = u32_at(b, 8);
    if version != VERSION {
        return Err(StateError::UnsupportedVersion { file: file.into(), found: version, supported: VERSION });
    }

    // An intact checksum means the file is as it was written, so a layout
    // problem is a bad writer, not damage; without it, the layout says
    // whether the file was cut short or corrupted.
    let checksum = (len >= FILE_HEADER + CHECKSUM).then(|| {
        let stored = u32_at(b, len - CHECKSUM);
        let computed = crc32fast::hash(&b[..len - CHECKSUM]);
        (stored, computed)
    });
    let intact = matches!(checksum, Some((s, c)) if s == c);
    let mismatch = || {
        let (stored, computed) = checksum.unwrap_or_default();
        StateError::Checksum { file: file.into(), at: (len - CHECKSUM) as u64, stored, computed }
    };
    let headers = match walk(b) {
        Walk::Short { what, needed } if !intact => return Err(truncated(&what, needed)),
        Walk::Short { what, needed } => {
            return Err(invalid(len, "file length", &format!("{needed} bytes, to hold {what}"), format!("{len}")))
        }
        Walk::BadEncoding { .. } if !intact => return Err(mismatch()),
        Walk::BadEncoding { at, selection, found } => {
            return Err(invalid(
                at,
                &format!("selection {selection} encoding"),
                "0 (dense) or 1 (sparse)",
                found.to_string(),
            ))
        }
        Walk::Complete { end, .. } if end < len => {
            return Err(invalid(end, "file length", &format!("the file to end at byte {end}"), format!("{len} bytes")))
        }
        Walk::Complete { .. } if !intact => return Err(mismatch()),
        Walk::Complete { headers, .. } => headers,
    };

    let mut selections: Vec<SelectionState> = Vec::with_capacity(headers.len());
    for (k, &at) in headers.iter().enumerate() {
        let field = |name: &str| format!("selection {k} {name}");
        let id = u32_at(b, at);
        if selections.iter().any(|s| s.id == id) {
            return Err(invalid(at, &field("id"), "an id no other selection in the file has", id.to_string()));
        }
        let mode = match b[at + 4] {
            0 => EditMode::Erase,
            1 => EditMode::Select,
            m => return Err(invalid(at + 4, &field("mode"), "0 (erase) or 1 (select)", m.to_string())),
        };
        let reserved = u16::from_le_bytes([b[at + 6], b[at + 7]]);
        if reserved != 0 {
            return Err(invalid(at + 6, &field("reserved"), "0", reserved.to_string()));
        }
        let vertex_count = u32_at(b, at + 8);
        let entries = u32_at(b, at + 12) as usize;
        let mesh_hash = u64::from_le_bytes(b[at + 16..at + 24].try_into().unwrap_or_default());
        let payload = at + SELECTION_HEADER;
        let finite = |p: [f32; 3], at: usize, what: String| {
            if p.iter().all(|c| c.is_finite()) {
                Ok(p)
            } else {
                Err(invalid(at, &what, "a finite position", format!("{p:?}")))
            }
        };
        let deformation = if b[at + 5] == ENCODING_DENSE {
            if entries != vertex_count as usize {
                return Err(invalid(
                    at + 12,
                    &field("entry count"),
                    &format!("{vertex_count}, the vertex count, for a dense selection"),
                    entries.to_string(),
                ));
            }
            let positions = (0..entries)
                .map(|i| {
                    let p = payload + i * DENSE_ENTRY;
                    finite(f32x3_at(b, p), p, field(&format!("vertex {i}")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            Deformation::Dense(positions)
        } else {
            let mut moved = Vec::with_capacity(entries);
            let mut next_min = 0u64;
            for e in 0..entries {
                let p = payload + e * SPARSE_ENTRY;
                let index = u32_at(b, p);
                if (index as u64) < next_min || index >= vertex_count {
                    let expected = format!("an index in {next_min}..{vertex_count}, increasing");
                    return Err(invalid(p, &field(&format!("entry {e} index")), &expected, index.to_string()));
                }
                next_min = index as u64 + 1;
                moved.push((index, finite(f32x3_at(b, p + 4), p + 4, field(&format!("vertex {index}")))?));
            }
            Deformation::Sparse(moved)
        };
        selections.push(SelectionState { id, mode, vertex_count, mesh_hash, deformation });
    }
    Ok(State { selections })
}

fn describe(vertex_count: u32, hash: u64) -> String {
    format!("{vertex_count} vertices and mesh hash {hash:#018x}")
}

fn ids(list: impl Iterator<Item = u32>) -> String {
    let v: Vec<String> = list.map(|i| i.to_string()).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

fn check_meshes(state: &State, expected: &[ExpectedSelection], file: &str) -> Result<(), StateError> {
    let selections_error = || StateError::Selections {
        file: file.into(),
        expected: format!("the selections {}", ids(expected.iter().map(|e| e.id))),
        found: format!("the selections {}", ids(state.selections.iter().map(|s| s.id))),
    };
    if expected.len() != state.selections.len() {
        return Err(selections_error());
    }
    for s in &state.selections {
        let Some(e) = expected.iter().find(|e| e.id == s.id) else {
            return Err(selections_error());
        };
        if (e.vertex_count, e.mesh_hash) != (s.vertex_count, s.mesh_hash) {
            return Err(StateError::WrongMesh {
                file: file.into(),
                id: s.id,
                expected: describe(e.vertex_count, e.mesh_hash),
                found: describe(s.vertex_count, s.mesh_hash),
            });
        }
    }
    Ok(())
}

/// Reads a state file made for the meshes `expected` describes: the file's
/// selections must be exactly those, each made for a mesh with that vertex
/// count and [`mesh_hash`]. On any error nothing has changed, so the
/// caller keeps its current state.
pub fn load_state(path: &Path, expected: &[ExpectedSelection]) -> Result<State, StateError> {
    let file = path.display().to_string();
    let bytes = fs::read(path).map_err(|source| StateError::Read { file: file.clone(), source })?;
    let state = decode(&bytes, &file)?;
    check_meshes(&state, expected, &file)?;
    Ok(state)
}

/// Writes `state` to `path` atomically and returns the file's size. If it
/// fails, whatever file was at `path` is unchanged and no temporary file
/// is left behind.
pub fn save_state(path: &Path, state: &State) -> Result<usize, StateError> {
    let bytes = state.encode();
    crate::files::write_atomic(path, &bytes)
        .map_err(|source| StateError::Write { file: path.display().to_string(), source })?;
    Ok(bytes.len())
}

#[cfg(test)]
mod tests;
