//! Tests of the saved editing state: round trips exact to the bit, every
//! refusal of a damaged or mismatched file, and atomic saves that leave the
//! old file whole when a write fails at any stage.

use super::*;
use crate::edit::test_rng::{Rng, TestValues};
use crate::files::{write_hooked, Stage};
use std::io::Write;
use std::path::PathBuf;

/// A fresh empty folder under the system's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-state-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn bits(v: &[[f32; 3]]) -> Vec<[u32; 3]> {
    v.iter().map(|p| p.map(f32::to_bits)).collect()
}

/// An original mesh (random positions, a triangle list over them) and a
/// deformed copy with `moved` vertices changed.
fn mesh(rng: &mut Rng, n: usize, moved: usize) -> (Vec<[f32; 3]>, Vec<u32>, Vec<[f32; 3]>) {
    let original = rng.buffer(n);
    let indices: Vec<u32> = (0..n as u32 * 2).map(|i| (i * 7) % n as u32).collect();
    let mut current = original.clone();
    for k in 0..moved {
        let i = (k * 13) % n;
        current[i] = [rng.finite_f32(), rng.finite_f32(), current[i][2]];
    }
    (original, indices, current)
}

fn small_state() -> (State, Vec<Vec<[f32; 3]>>) {
    let mut rng = Rng(21);
    let (o1, i1, c1) = mesh(&mut rng, 6, 1);
    let (o2, i2, c2) = mesh(&mut rng, 3, 3);
    let a = SelectionState::capture(0, EditMode::Erase, &o1, &i1, &c1).unwrap();
    let b = SelectionState::capture(7, EditMode::Select, &o2, &i2, &c2).unwrap();
    assert!(matches!(a.deformation(), Deformation::Sparse(_)));
    assert!(matches!(b.deformation(), Deformation::Dense(_)));
    (State::new(vec![a, b]).unwrap(), vec![o1, o2])
}

#[test]
fn round_trip_is_bit_exact() {
    let mut rng = Rng(1);
    let (o1, i1, c1) = mesh(&mut rng, 3000, 200);
    let (o2, i2, c2) = mesh(&mut rng, 500, 450);
    let s1 = SelectionState::capture(2, EditMode::Erase, &o1, &i1, &c1).unwrap();
    let s2 = SelectionState::capture(5, EditMode::Select, &o2, &i2, &c2).unwrap();
    assert_eq!(s1.mesh_hash(), mesh_hash(&o1, &i1));
    let state = State::new(vec![s1, s2]).unwrap();
    let dir = scratch("round-trip");
    let path = dir.join("edit.state");
    let size = save_state(&path, &state).unwrap();
    assert_eq!(size as u64, fs::metadata(&path).unwrap().len());
    assert_eq!(size, state.encoded_bytes());
    let expected = [(2, 3000, mesh_hash(&o1, &i1)).into(), (5, 500, mesh_hash(&o2, &i2)).into()];
    let loaded = load_state(&path, &expected).unwrap();
    assert_eq!(loaded.encode(), state.encode());
    let sel = loaded.selection(2).unwrap();
    assert_eq!((sel.mode(), sel.vertex_count()), (EditMode::Erase, 3000));
    assert_eq!(loaded.selection(5).unwrap().mode(), EditMode::Select);
    assert_eq!(bits(&sel.positions(&o1).unwrap()), bits(&c1));
    assert_eq!(bits(&loaded.selection(5).unwrap().positions(&o2).unwrap()), bits(&c2));
    // Saving over an existing file replaces it and leaves no temporary file.
    save_state(&path, &State::default()).unwrap();
    assert_eq!(load_state(&path, &[]).unwrap(), State::default());
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_smaller_encoding_is_chosen() {
    // The typical case: a 30k-vertex mesh with 2k vertices moved.
    let mut rng = Rng(2);
    let (o, i, c) = mesh(&mut rng, 30_000, 2000);
    let s = SelectionState::capture(0, EditMode::Erase, &o, &i, &c).unwrap();
    let Deformation::Sparse(moved) = s.deformation() else { panic!("expected a sparse selection") };
    assert_eq!(moved.len(), 2000);
    let state = State::new(vec![s]).unwrap();
    assert_eq!(state.encode().len(), 16 + 24 + 2000 * 16 + 4);
    // Three quarters moved or more: every position is cheaper.
    let (o, i, c) = mesh(&mut rng, 400, 300);
    let s = SelectionState::capture(0, EditMode::Erase, &o, &i, &c).unwrap();
    assert!(matches!(s.deformation(), Deformation::Dense(p) if p.len() == 400));
    let (o, i, c) = mesh(&mut rng, 400, 299);
    let s = SelectionState::capture(0, EditMode::Erase, &o, &i, &c).unwrap();
    assert!(matches!(s.deformation(), Deformation::Sparse(m) if m.len() == 299));
    // Untouched: nothing but the header.
    let s = SelectionState::capture(0, EditMode::Erase, &o, &i, &o).unwrap();
    assert_eq!(s.encoded_bytes(), 24);
    assert_eq!(bits(&s.positions(&o).unwrap()), bits(&o));
}

#[test]
fn every_truncation_is_refused() {
    let (state, _) = small_state();
    let bytes = state.encode();
    assert!(bytes.len() > 100, "{} bytes", bytes.len());
    for n in 0..bytes.len() {
        match decode(&bytes[..n], "cut.state") {
            Err(StateError::Truncated { at, needed, .. }) => {
                assert_eq!(at, n as u64);
                assert!(needed > n as u64 && needed <= bytes.len() as u64, "cut at {n}: needs {needed}");
            }
            other => panic!("cut at {n}: expected a truncation error, got {other:?}"),
        }
    }
    let msg = decode(&bytes[..40], "cut.state").unwrap_err().to_string();
    assert!(msg.starts_with("cut.state: truncated at byte 40: selection 0's"), "{msg}");
    assert!(decode(&bytes, "whole.state").is_ok());
}

#[test]
fn every_flipped_bit_is_refused() {
    let (state, _) = small_state();
    let bytes = state.encode();
    for at in 0..bytes.len() {
        for bit in 0..8 {
            let mut b = bytes.clone();
            b[at] ^= 1 << bit;
            let err = decode(&b, "x.state").expect_err("a flipped bit must be refused");
            match at {
                0..=7 => assert!(matches!(err, StateError::BadMagic { .. }), "{err}"),
                8..=11 => assert!(matches!(err, StateError::UnsupportedVersion { .. }), "{err}"),
                _ => assert!(
                    matches!(
                        err,
                        StateError::Checksum { .. } | StateError::Truncated { .. } | StateError::Invalid { .. }
                    ),
                    "{err}"
                ),
            }
        }
    }
    // A flipped position byte: the checksum catches it.
    let mut b = bytes.clone();
    b[16 + 24 + 6] ^= 0x10;
    let msg = decode(&b, "x.state").unwrap_err().to_string();
    assert!(msg.starts_with("x.state: checksum mismatch"), "{msg}");
    let mut b = bytes.clone();
    b[..8].copy_from_slice(b"LOUPEST0");
    assert!(decode(&b, "x.state").unwrap_err().to_string().contains("found \"LOUPEST0\""));
    let mut b = bytes;
    b[8] = 2;
    assert!(decode(&b, "x.state").unwrap_err().to_string().contains("version 2; expected version 1"));
}

/// Rewrites a field and the checksum, as a faulty writer would.
fn rewritten(bytes: &[u8], at: usize, value: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[at..at + value.len()].copy_from_slice(value);
    let n = b.len() - 4;
    let crc = crc32fast::hash(&b[..n]);
    b[n..].copy_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn inconsistent_contents_are_refused() {
    let (state, _) = small_state();
    let bytes = state.encode();
    let field_of = |b: Vec<u8>| match decode(&b, "w.state") {
        Err(StateError::Invalid { field, .. }) => field,
        other => panic!("expected an invalid field, got {other:?}"),
    };
    // Selection 0 (sparse, one entry) starts at 16; selection 1 (dense) after it.
    assert_eq!(field_of(rewritten(&bytes, 16 + 4, &[9])), "selection 0 mode");
    assert_eq!(field_of(rewritten(&bytes, 16 + 5, &[4])), "selection 0 encoding");
    assert_eq!(field_of(rewritten(&bytes, 16 + 6, &[1])), "selection 0 reserved");
    assert_eq!(field_of(rewritten(&bytes, 16 + 24, &99u32.to_le_bytes())), "selection 0 entry 0 index");
    assert_eq!(field_of(rewritten(&bytes, 16 + 28, &f32::NAN.to_le_bytes())), "selection 0 vertex 0");
    let second = 16 + 24 + 16;
    assert_eq!(field_of(rewritten(&bytes, second, &0u32.to_le_bytes())), "selection 1 id");
    assert_eq!(field_of(rewritten(&bytes, second + 8, &4u32.to_le_bytes())), "selection 1 entry count");
    assert_eq!(field_of(rewritten(&bytes, 12, &1u32.to_le_bytes())), "file length");
    let msg = decode(&rewritten(&bytes, 16 + 4, &[9]), "w.state").unwrap_err().to_string();
    assert_eq!(msg, "w.state: byte 20: selection 0 mode: expected 0 (erase) or 1 (select), found 9");
}

#[test]
fn a_state_for_another_mesh_is_refused() {
    let (state, originals) = small_state();
    let dir = scratch("wrong-mesh");
    let path = dir.join("s.state");
    save_state(&path, &state).unwrap();
    let good = state.expected();
    assert!(load_state(&path, &good).is_ok());
    let mut other_hash = good.clone();
    other_hash[1].mesh_hash ^= 1;
    let msg = load_state(&path, &other_hash).unwrap_err().to_string();
    assert!(msg.contains("s.state: selection 7 was made for another mesh"), "{msg}");
    assert!(msg.contains(&format!("expected 3 vertices and mesh hash {:#018x}", other_hash[1].mesh_hash)), "{msg}");
    assert!(msg.contains(&format!("found 3 vertices and mesh hash {:#018x}", good[1].mesh_hash)), "{msg}");
    let mut other_count = good.clone();
    other_count[0].vertex_count = 30_000;
    assert!(matches!(load_state(&path, &other_count), Err(StateError::WrongMesh { id: 0, .. })));
    let msg = load_state(&path, &good[..1]).unwrap_err().to_string();
    assert!(msg.ends_with("selections: expected the selections 0, found the selections 0, 7"), "{msg}");
    let mut renamed = good.clone();
    renamed[1].id = 8;
    assert!(matches!(load_state(&path, &renamed), Err(StateError::Selections { .. })));
    // Expanding onto the wrong original is refused too.
    let sel = state.selection(0).unwrap();
    assert!(matches!(sel.positions(&originals[1]), Err(StateError::Selection { id: 0, .. })));
    assert!(matches!(load_state(&dir.join("missing.state"), &good), Err(StateError::Read { .. })));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_save_leaves_the_old_file() {
    let (state, _) = small_state();
    let dir = scratch("atomic");
    let path = dir.join("keep.state");
    save_state(&path, &State::default()).unwrap();
    let old = fs::read(&path).unwrap();
    let new = state.encode();
    let stages = ["created", "half written", "written", "synced"];
    for stage in stages {
        let fail = |at: &str| {
            if at == stage {
                Err(io::Error::other(format!("injected at {at}")))
            } else {
                Ok(())
            }
        };
        let mut fill = |w: &mut dyn Write| {
            w.write_all(&new[..new.len() / 2])?;
            fail("half written")?;
            w.write_all(&new[new.len() / 2..])
        };
        let err = write_hooked(&path, &mut fill, &mut |s| {
            fail(match s {
                Stage::Created => "created",
                Stage::Written => "written",
                Stage::Synced => "synced",
            })
        })
        .unwrap_err();
        assert!(err.to_string().contains("injected"));
        assert_eq!(fs::read(&path).unwrap(), old, "failure at {stage:?}");
        let names: Vec<_> = fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("keep.state")], "failure at {stage:?}");
    }
    // A folder that does not exist: an error naming the file, nothing made.
    let missing = dir.join("no-such-folder").join("keep.state");
    let msg = save_state(&missing, &state).unwrap_err().to_string();
    assert!(msg.starts_with(&missing.display().to_string()) && msg.contains("cannot write"), "{msg}");
    assert!(!dir.join("no-such-folder").exists());
    // A path that is a folder: the rename fails, the folder stays.
    let sub = dir.join("sub");
    fs::create_dir(&sub).unwrap();
    fs::write(sub.join("inside"), b"x").unwrap();
    assert!(matches!(save_state(&sub, &state), Err(StateError::Write { .. })));
    assert_eq!(fs::read(sub.join("inside")).unwrap(), b"x");
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 2);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn inconsistent_captures_are_refused() {
    let o = vec![[0.0f32; 3]; 4];
    assert!(matches!(
        SelectionState::capture(1, EditMode::Erase, &o, &[], &o[..3]),
        Err(StateError::Selection { id: 1, .. })
    ));
    let mut c = o.clone();
    c[2][1] = f32::INFINITY;
    let msg = SelectionState::capture(1, EditMode::Erase, &o, &[], &c).unwrap_err().to_string();
    assert!(msg.starts_with("selection 1: vertex 2: expected a finite position"), "{msg}");
    let s = SelectionState::capture(3, EditMode::Erase, &o, &[], &o).unwrap();
    assert!(matches!(State::new(vec![s.clone(), s]), Err(StateError::Selection { id: 3, .. })));
}

#[test]
fn the_mesh_hash_sees_every_bit() {
    let p = vec![[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0], [0.0, 0.0, 0.0]];
    let i = vec![0u32, 1, 2];
    let h = mesh_hash(&p, &i);
    assert_eq!(h, mesh_hash(&p.clone(), &i.clone()));
    let mut q = p.clone();
    q[2][0] = -0.0;
    assert_ne!(h, mesh_hash(&q, &i));
    assert_ne!(h, mesh_hash(&p, &[0, 2, 1]));
    // The counts are hashed, so moving data between the lists changes it.
    assert_ne!(mesh_hash(&[], &[0, 0, 0]), mesh_hash(&[[0.0; 3]], &[]));
    // FNV-1a's published value for no input, before the counts.
    assert_eq!(mesh_hash(&[], &[]), {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for _ in 0..16 {
            h = h.wrapping_mul(0x100_0000_01b3);
        }
        h
    });
}
