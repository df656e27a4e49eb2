//! The thin ash layer.
