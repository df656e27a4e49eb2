//! Image states and the barriers between them: every [`Image`] remembers
//! the stages, accesses and layout of its last use in recording order, and
//! a pass asks for the state it needs ([`Image::require`]); the barrier
//! starts from the recorded state, so no pass assumes what its predecessor
//! left. Recording order is submission order everywhere in Loupe (one
//! queue, each command buffer submitted as soon as it is recorded), so the
//! recorded state is what the GPU will find; a recording that is never
//! submitted puts the states back ([`SavedStates`]).
//!
//! A pass declares the images it uses in one [`PassImages`]; debug builds
//! check that what it samples through its descriptors is declared there in
//! the layout the descriptors name.

use std::cell::Cell;

use ash::vk;

use super::context::Context;
use super::error::GpuError;
use super::pipeline::image_range_barrier;
use super::resources::{aspect_of, Image};

/// The stages and accesses of an image's last use and the layout it left.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageState {
    pub stage: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub layout: vk::ImageLayout,
}

impl ImageState {
    /// A new image: nothing used it, its contents are undefined.
    pub const UNDEFINED: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::NONE,
        access: vk::AccessFlags2::NONE,
        layout: vk::ImageLayout::UNDEFINED,
    };
    /// Sampled by fragment shaders.
    pub const FRAGMENT_SAMPLED: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
        access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    };
    /// Sampled by compute shaders.
    pub const COMPUTE_SAMPLED: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::COMPUTE_SHADER,
        access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    };
    /// Written as a colour attachment without reading it.
    pub const COLOR_WRITE: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
        access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    };
    /// Blended into or loaded as a colour attachment.
    pub const COLOR_READ_WRITE: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
        access: vk::AccessFlags2::from_raw(
            vk::AccessFlags2::COLOR_ATTACHMENT_WRITE.as_raw() | vk::AccessFlags2::COLOR_ATTACHMENT_READ.as_raw(),
        ),
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    };
    /// Cleared, tested and written as a depth/stencil attachment.
    pub const DEPTH_STENCIL: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::from_raw(
            vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS.as_raw()
                | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS.as_raw(),
        ),
        access: vk::AccessFlags2::from_raw(
            vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ.as_raw()
                | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE.as_raw(),
        ),
        layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    /// The source of a copy.
    pub const COPY_SOURCE: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::COPY,
        access: vk::AccessFlags2::TRANSFER_READ,
        layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    };
    /// The destination of a copy.
    pub const COPY_DESTINATION: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::COPY,
        access: vk::AccessFlags2::TRANSFER_WRITE,
        layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    };
    /// The destination of a blit.
    pub const BLIT_DESTINATION: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::BLIT,
        access: vk::AccessFlags2::TRANSFER_WRITE,
        layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    };
    /// The source of a blit.
    pub const BLIT_SOURCE: ImageState = ImageState {
        stage: vk::PipelineStageFlags2::BLIT,
        access: vk::AccessFlags2::TRANSFER_READ,
        layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    };

    /// The accesses of this state that write.
    fn writes(&self) -> vk::AccessFlags2 {
        let writes = vk::AccessFlags2::SHADER_WRITE
            | vk::AccessFlags2::SHADER_STORAGE_WRITE
            | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE
            | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE
            | vk::AccessFlags2::TRANSFER_WRITE
            | vk::AccessFlags2::HOST_WRITE
            | vk::AccessFlags2::MEMORY_WRITE;
        self.access & writes
    }
}

/// An image's recorded state, kept beside it.
pub(super) type Tracked = Cell<ImageState>;

impl Image {
    /// The state the commands recorded so far leave this image in.
    pub fn state(&self) -> ImageState {
        self.state.get()
    }

    /// Records what it takes for the commands recorded next to use the
    /// image in state `to`, keeping its contents: a barrier from the
    /// recorded state, or none where the reads that follow the last write
    /// in this layout already cover `to`.
    pub fn require(&self, ctx: &Context, cmd: vk::CommandBuffer, to: ImageState) {
        let from = self.state.get();
        let reads = from.layout == to.layout
            && from.layout != vk::ImageLayout::UNDEFINED
            && from.writes().is_empty()
            && to.writes().is_empty();
        if !reads {
            self.barrier(ctx, cmd, from, from.layout, to);
            return;
        }
        if !(from.stage.contains(to.stage) && from.access.contains(to.access)) {
            // A read at a new stage: chained to the earlier reads, which
            // the last write was made visible to.
            self.barrier(ctx, cmd, from, from.layout, to);
        }
        // The next writer waits for every read since.
        self.state.set(ImageState { stage: from.stage | to.stage, access: from.access | to.access, ..from });
    }

    /// As [`Image::require`], for a use that overwrites what it reads of
    /// the image: its contents may go (the transition starts from UNDEFINED).
    pub fn require_discarding(&self, ctx: &Context, cmd: vk::CommandBuffer, to: ImageState) {
        let from = self.state.get();
        self.barrier(ctx, cmd, from, vk::ImageLayout::UNDEFINED, to);
    }

    fn barrier(&self, ctx: &Context, cmd: vk::CommandBuffer, from: ImageState, old: vk::ImageLayout, to: ImageState) {
        let range = Image::full_range(self.desc.layers).aspect_mask(aspect_of(self.desc.format));
        // Earlier reads need only an execution dependency; earlier writes
        // must also be made available.
        image_range_barrier(
            ctx,
            cmd,
            self.raw,
            range,
            (from.stage, from.writes(), old),
            (to.stage, to.access, to.layout),
        );
        self.state.set(to);
    }
}

/// The recorded states of some images, to put back where the commands
/// recorded after it never reach the GPU (a failed submit).
#[must_use = "restore the states if the recording is not submitted"]
pub struct SavedStates {
    states: Vec<(vk::Image, ImageState)>,
}

impl SavedStates {
    pub fn of(images: &[&Image]) -> SavedStates {
        SavedStates { states: images.iter().map(|i| (i.raw, i.state())).collect() }
    }

    /// Puts the saved states back on `images` (those saved, matched by handle).
    pub fn restore(&self, images: &[&Image]) {
        for image in images {
            if let Some((_, s)) = self.states.iter().find(|(raw, _)| *raw == image.raw) {
                image.state.set(*s);
            }
        }
    }
}

impl Context {
    /// [`Context::submit_and_wait`] for a recording that uses `images`: if
    /// it fails, they get back the states they had before it.
    pub fn submit_tracked<R>(
        &self,
        name: &str,
        images: &[&Image],
        record: impl FnOnce(vk::CommandBuffer) -> R,
    ) -> Result<R, GpuError> {
        let saved = SavedStates::of(images);
        let result = self.submit_and_wait(name, record);
        if result.is_err() {
            saved.restore(images);
        }
        result
    }
}

/// The images one pass recording uses and the states it needs them in.
/// Recording it ([`PassImages::require`]) records the barriers, before the
/// pass's own commands.
pub struct PassImages<'a> {
    pub pass: &'static str,
    /// Read only: sampled or copied from, contents kept.
    pub reads: Vec<(&'a Image, ImageState)>,
    /// Written, contents kept where the pass does not write them.
    pub writes: Vec<(&'a Image, ImageState)>,
    /// Written all over (or only scratch): their contents may go.
    pub overwrites: Vec<(&'a Image, ImageState)>,
}

impl<'a> PassImages<'a> {
    pub fn new(pass: &'static str) -> Self {
        PassImages { pass, reads: Vec::new(), writes: Vec::new(), overwrites: Vec::new() }
    }

    pub fn read(mut self, image: &'a Image, state: ImageState) -> Self {
        self.reads.push((image, state));
        self
    }

    pub fn write(mut self, image: &'a Image, state: ImageState) -> Self {
        self.writes.push((image, state));
        self
    }

    pub fn overwrite(mut self, image: &'a Image, state: ImageState) -> Self {
        self.overwrites.push((image, state));
        self
    }

    /// Records the transitions into the declared states.
    pub fn require(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        for &(image, state) in self.reads.iter().chain(&self.writes) {
            image.require(ctx, cmd, state);
        }
        for &(image, state) in &self.overwrites {
            image.require_discarding(ctx, cmd, state);
        }
    }

    /// Debug builds: every image the pass samples through its descriptors
    /// (`sampled`: the image and the layout its descriptor names) is among
    /// its declared reads in that layout, and the recording has put it there.
    pub fn check_sampled(&self, sampled: &[(vk::Image, vk::ImageLayout)]) {
        if cfg!(debug_assertions) {
            for &(raw, layout) in sampled {
                let declared = self.reads.iter().find(|(i, s)| i.raw == raw && s.layout == layout);
                let Some((image, _)) = declared else {
                    panic!("pass {} samples image {raw:?} in {layout:?} but does not declare that read", self.pass);
                };
                let now = image.state().layout;
                assert_eq!(now, layout, "pass {} samples image {raw:?} while it is in {now:?}", self.pass);
            }
        }
    }
}
