//! The std140 layouts the shaders declare against the Rust structs that
//! fill them: every uniform and push-constant block of every shader in
//! glsl/, and the std140 storage buffers Rust fills from a struct
//! ([`STD140_BUFFERS`]: the frame's uniforms), must have a `#[repr(C)]`
//! struct here with the same members, in the same order, at the same
//! offsets, and the same size. The layouts are read
//! from the SPIR-V build.rs writes: member names from the unoptimized
//! modules (glslc -O drops them), and the optimized modules (what the
//! driver gets) must declare the same offsets.

use std::collections::HashMap;
use std::mem::{offset_of, size_of};

use super::brush::BrushUniforms;
use super::gradient::GradientPush;
use super::shaders;
use super::uniforms::{FrameUniforms, LookUniforms, PrepassPush};

// SPIR-V opcodes, decorations and storage classes (the SPIR-V spec, 3.x).
const OP_NAME: u32 = 5;
const OP_MEMBER_NAME: u32 = 6;
const OP_TYPE_INT: u32 = 21;
const OP_TYPE_FLOAT: u32 = 22;
const OP_TYPE_VECTOR: u32 = 23;
const OP_TYPE_MATRIX: u32 = 24;
const OP_TYPE_ARRAY: u32 = 28;
const OP_TYPE_STRUCT: u32 = 30;
const OP_TYPE_POINTER: u32 = 32;
const OP_CONSTANT: u32 = 43;
const OP_VARIABLE: u32 = 59;
const OP_DECORATE: u32 = 71;
const OP_MEMBER_DECORATE: u32 = 72;
const DECORATION_ARRAY_STRIDE: u32 = 6;
const DECORATION_MATRIX_STRIDE: u32 = 7;
const DECORATION_BINDING: u32 = 33;
const DECORATION_DESCRIPTOR_SET: u32 = 34;
const DECORATION_OFFSET: u32 = 35;
const STORAGE_UNIFORM: u32 = 2;
const STORAGE_PUSH_CONSTANT: u32 = 9;
const STORAGE_STORAGE_BUFFER: u32 = 12;

/// The storage-buffer blocks (std140) that a Rust struct fills; the others
/// (arrays the shaders index) have no struct.
const STD140_BUFFERS: &[&str] = &["Frame"];

/// One uniform or push-constant block as a shader declares it.
#[derive(Debug, PartialEq)]
struct Block {
    /// The block's type name (`Frame`), if the module keeps names.
    name: Option<String>,
    /// Uniform or push constant, descriptor set and binding (push
    /// constants: none).
    storage: u32,
    set: Option<u32>,
    binding: Option<u32>,
    /// Each member's name (if kept) and byte offset.
    members: Vec<(Option<String>, u32)>,
    /// Offset of the last member plus its size.
    size: u32,
}

fn words(bytes: &[u8]) -> Vec<u32> {
    bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn string(words: &[u32]) -> String {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).take_while(|&b| b != 0).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// What the walk collects of a module: types, names and decorations by id.
#[derive(Default)]
struct Module {
    names: HashMap<u32, String>,
    member_names: HashMap<(u32, u32), String>,
    /// Operands of every type instruction, by result id.
    types: HashMap<u32, (u32, Vec<u32>)>,
    constants: HashMap<u32, u32>,
    decorations: HashMap<(u32, u32), u32>,
    member_decorations: HashMap<(u32, u32, u32), u32>,
    /// (result id, storage class, pointee) of every pointer type.
    pointers: HashMap<u32, (u32, u32)>,
    /// (variable id, pointer type id, storage class).
    variables: Vec<(u32, u32, u32)>,
}

impl Module {
    fn parse(bytes: &[u8], file: &str) -> Module {
        let w = words(bytes);
        assert!(w.len() > 5 && w[0] == 0x0723_0203, "{file}: not SPIR-V");
        let mut m = Module::default();
        let mut i = 5;
        while i < w.len() {
            let (count, op) = ((w[i] >> 16) as usize, w[i] & 0xffff);
            assert!(count > 0 && i + count <= w.len(), "{file}: bad instruction at word {i}");
            let a = &w[i + 1..i + count];
            match op {
                OP_NAME => {
                    m.names.insert(a[0], string(&a[1..]));
                }
                OP_MEMBER_NAME => {
                    m.member_names.insert((a[0], a[1]), string(&a[2..]));
                }
                OP_TYPE_INT | OP_TYPE_FLOAT | OP_TYPE_VECTOR | OP_TYPE_MATRIX | OP_TYPE_ARRAY | OP_TYPE_STRUCT => {
                    m.types.insert(a[0], (op, a[1..].to_vec()));
                }
                OP_TYPE_POINTER => {
                    m.pointers.insert(a[0], (a[1], a[2]));
                }
                OP_CONSTANT => {
                    m.constants.insert(a[1], a[2]);
                }
                OP_VARIABLE => m.variables.push((a[1], a[0], a[2])),
                OP_DECORATE if a.len() >= 3 => {
                    m.decorations.insert((a[0], a[1]), a[2]);
                }
                OP_MEMBER_DECORATE if a.len() >= 4 => {
                    m.member_decorations.insert((a[0], a[1], a[2]), a[3]);
                }
                _ => {}
            }
            i += count;
        }
        m
    }

    /// The std140 size of a value of type `ty`, as member `member` of
    /// struct `parent` (a matrix's stride is a member decoration).
    fn size_of(&self, ty: u32, parent: u32, member: u32) -> u32 {
        let (op, a) = &self.types[&ty];
        match *op {
            OP_TYPE_INT | OP_TYPE_FLOAT => a[0] / 8,
            OP_TYPE_VECTOR => self.size_of(a[0], parent, member) * a[1],
            OP_TYPE_MATRIX => self.member_decorations[&(parent, member, DECORATION_MATRIX_STRIDE)] * a[1],
            OP_TYPE_ARRAY => self.decorations[&(ty, DECORATION_ARRAY_STRIDE)] * self.constants[&a[1]],
            OP_TYPE_STRUCT => self.struct_size(ty),
            _ => unreachable!("only type instructions are collected"),
        }
    }

    fn struct_size(&self, ty: u32) -> u32 {
        let members = &self.types[&ty].1;
        let Some(&last) = members.last() else { return 0 };
        let k = members.len() as u32 - 1;
        self.member_decorations[&(ty, k, DECORATION_OFFSET)] + self.size_of(last, ty, k)
    }

    /// Every uniform and push-constant block, and the storage buffers of
    /// [`STD140_BUFFERS`], in declaration order.
    fn blocks(&self) -> Vec<Block> {
        let mut blocks = Vec::new();
        for &(var, pointer, storage) in &self.variables {
            let ty = self.pointers[&pointer].1;
            let filled = |name: &str| STD140_BUFFERS.contains(&name);
            // Unoptimized modules keep the name; an optimized one's buffer
            // is told by its binding (the frame's is binding 0 of set 0).
            let frame_binding = self.decorations.get(&(var, DECORATION_BINDING)) == Some(&0)
                && self.decorations.get(&(var, DECORATION_DESCRIPTOR_SET)) == Some(&0);
            let buffer = storage == STORAGE_STORAGE_BUFFER && self.names.get(&ty).map_or(frame_binding, |n| filled(n));
            if storage != STORAGE_UNIFORM && storage != STORAGE_PUSH_CONSTANT && !buffer {
                continue;
            }
            let Some((OP_TYPE_STRUCT, members)) = self.types.get(&ty) else { continue };
            blocks.push(Block {
                name: self.names.get(&ty).cloned(),
                storage,
                set: self.decorations.get(&(var, DECORATION_DESCRIPTOR_SET)).copied(),
                binding: self.decorations.get(&(var, DECORATION_BINDING)).copied(),
                members: (0..members.len() as u32)
                    .map(|k| {
                        (self.member_names.get(&(ty, k)).cloned(), self.member_decorations[&(ty, k, DECORATION_OFFSET)])
                    })
                    .collect(),
                size: self.struct_size(ty),
            });
        }
        blocks
    }
}

/// A Rust struct that fills a block: its name, size and (field, offset).
struct RustLayout {
    block: &'static str,
    rust: &'static str,
    size: usize,
    fields: Vec<(&'static str, usize)>,
}

/// The layout of `$ty`, whose fields are named as the block's members.
macro_rules! layout {
    ($block:literal => $ty:ident { $($field:ident),* $(,)? }) => {
        RustLayout {
            block: $block,
            rust: stringify!($ty),
            size: size_of::<$ty>(),
            fields: vec![$((stringify!($field), offset_of!($ty, $field))),*],
        }
    };
}

fn rust_layouts() -> Vec<RustLayout> {
    vec![
        layout!("Frame" => FrameUniforms {
            view_to_tex, grad_to_view, extent, march,
            region_view_to_local, region_shape, region_planes, viewport, region_rect,
        }),
        layout!("Push" => PrepassPush { index_to_clip, index_to_view }),
        layout!("Brush" => BrushUniforms {
            mesh_to_view, view_to_mesh, view_to_local, local_to_view, shape, extent, counts, layer, bound,
        }),
        layout!("GradientPush" => GradientPush { slab }),
        layout!("Looks" => LookUniforms { texel, region_lut, region_mip, region_light, region_info }),
    ]
}

fn read(path: &str) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Each shader's blocks against the Rust layouts; the messages say what
/// differs. Empty when all agree.
fn mismatches(rust: &[RustLayout]) -> Vec<String> {
    let mut errors = Vec::new();
    let mut used = vec![false; rust.len()];
    for &(file, path) in shaders::UNOPTIMIZED {
        for block in Module::parse(&read(path), file).blocks() {
            let name = block.name.clone().unwrap_or_default();
            let Some(k) = rust.iter().position(|r| r.block == name) else {
                errors.push(format!("{file}: block {name} has no Rust struct in block_layouts.rs"));
                continue;
            };
            used[k] = true;
            let r = &rust[k];
            for k in 0..block.members.len().max(r.fields.len()) {
                let glsl = block.members.get(k).map(|(n, o)| (n.clone().unwrap_or_default(), *o as usize));
                let ours = r.fields.get(k).map(|&(n, o)| (n.to_string(), o));
                if glsl != ours {
                    errors.push(format!("{file}: member {k} of block {name} is {glsl:?}, of {} {ours:?}", r.rust));
                }
            }
            if block.size as usize != r.size {
                errors.push(format!("{file}: block {name} is {} bytes, {} is {}", block.size, r.rust, r.size));
            }
        }
    }
    for (r, used) in rust.iter().zip(used) {
        if !used {
            errors.push(format!("no shader declares block {} (filled by {})", r.block, r.rust));
        }
    }
    errors
}

#[test]
fn every_uniform_and_push_constant_block_matches_its_rust_struct() {
    let errors = mismatches(&rust_layouts());
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

#[test]
fn a_wrong_offset_is_caught() {
    let mut rust = rust_layouts();
    rust[0].fields[4].1 += 16;
    let errors = mismatches(&rust);
    assert!(errors.len() >= 2 && errors.iter().all(|e| e.contains("FrameUniforms")), "{errors:?}");
    let mut rust = rust_layouts();
    rust[2].size += 16;
    assert!(mismatches(&rust).iter().any(|e| e.contains("BrushUniforms is 352")), "{:?}", mismatches(&rust));
}

#[test]
fn the_optimized_shaders_keep_the_layouts() {
    assert_eq!(shaders::ALL.len(), shaders::UNOPTIMIZED.len());
    let mut compared = 0;
    for (&(file, path), &(named_file, named)) in shaders::ALL.iter().zip(shaders::UNOPTIMIZED) {
        assert_eq!(file, named_file);
        let with_names = Module::parse(&read(named), file).blocks();
        // The optimizer may drop a block nothing reads, never change one.
        for block in Module::parse(&read(path), file).blocks() {
            let same = |b: &&Block| (b.storage, b.set, b.binding) == (block.storage, block.set, block.binding);
            let Some(named) = with_names.iter().find(same) else { panic!("{file}: {block:?} only when optimized") };
            let offsets = |b: &Block| b.members.iter().map(|m| m.1).collect::<Vec<_>>();
            assert_eq!(offsets(&block), offsets(named), "{file}: {:?}", named.name);
            assert_eq!(block.size, named.size, "{file}: {:?}", named.name);
            compared += 1;
        }
    }
    assert!(compared >= 4, "{compared} blocks");
}
