//! Ownership of GPU objects during construction: a type that frees itself
//! implements [`Destroy`], and a [`Guard`] holds what a construction built
//! so far, freeing it if a later step fails, so a constructor is a
//! sequence of `?` that leaks nothing.

use super::context::Context;
use super::resources::{Buffer, Image};
use super::timestamps::Timestamps;

/// A GPU object (or a group of them) that frees itself.
pub trait Destroy {
    fn destroy(self, ctx: &Context);
}

impl Destroy for Image {
    fn destroy(self, ctx: &Context) {
        Image::destroy(self, ctx);
    }
}

impl Destroy for Buffer {
    fn destroy(self, ctx: &Context) {
        Buffer::destroy(self, ctx);
    }
}

impl Destroy for Timestamps {
    fn destroy(self, ctx: &Context) {
        Timestamps::destroy(self, ctx);
    }
}

impl<T: Destroy> Destroy for Option<T> {
    fn destroy(self, ctx: &Context) {
        if let Some(t) = self {
            t.destroy(ctx);
        }
    }
}

impl<T: Destroy> Destroy for Vec<T> {
    fn destroy(self, ctx: &Context) {
        self.into_iter().for_each(|t| t.destroy(ctx));
    }
}

/// Holds a part of an object under construction: dropped before
/// [`Guard::done`] (a later step returned an error), it frees the part.
pub struct Guard<'a, T: Destroy> {
    ctx: &'a Context,
    value: Option<T>,
}

impl<'a, T: Destroy> Guard<'a, T> {
    pub fn new(ctx: &'a Context, value: T) -> Self {
        Guard { ctx, value: Some(value) }
    }

    /// Construction went through: the part is the caller's.
    pub fn done(mut self) -> T {
        self.value.take().expect("taken only here")
    }
}

impl<T: Destroy> std::ops::Deref for Guard<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.value.as_ref().expect("taken only by done")
    }
}

impl<T: Destroy> std::ops::DerefMut for Guard<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        self.value.as_mut().expect("taken only by done")
    }
}

impl<T: Destroy> Drop for Guard<'_, T> {
    fn drop(&mut self) {
        if let Some(v) = self.value.take() {
            v.destroy(self.ctx);
        }
    }
}
