//! Recording a planned frame (the recording half of `Renderer`): one
//! function, [`Renderer::record`], records the passes for every caller —
//! the headless frame (pre-pass, raycast, readback), the kiosk's view
//! (pre-pass, raycast; the kiosk composes and presents), and the
//! pre-pass alone (the depth brush's lens) — with or without a timestamp
//! around each pass. Each pass asks its images for the state it needs.

use ash::vk;

use crate::gpu::pipeline::buffer_barrier;
use crate::gpu::{Buffer, Context, Timestamps};

use super::plan::{prepass_draws, FramePlan, Layers, Target};
use super::prepass::PrepassIo;
use super::raycast::RaycastIo;
use super::readback::record_copy_to_host;
use super::renderer::Renderer;
use super::uniforms::{Uniforms, LOOKS_OFFSET};

impl Renderer {
    /// Records `plan` into `cmd`: the pre-pass (unless the layers already
    /// hold it, [`Layers::Reuse`]; every pre-pass recorded counts in
    /// `prepass_serial`), then (if planned) the
    /// uniforms and the raycast, then (if `readback`) the copy of the
    /// output to the host; `timestamps` (reset by the caller) get a pair
    /// around each pass, the raycast's labelled `raycast_label`.
    pub(super) fn record(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        plan: &FramePlan,
        readback: bool,
        timestamps: Option<&Timestamps>,
        raycast_label: &'static str,
    ) {
        let pass = |name: &'static str, record: &dyn Fn()| {
            if let Some(t) = timestamps {
                t.begin(ctx, cmd, name);
            }
            record();
            if let Some(t) = timestamps {
                t.end(ctx, cmd);
            }
        };
        let t = &self.targets;
        if let Some(r) = &plan.raycast {
            write_uniforms(ctx, cmd, &t.uniforms, &r.uniforms);
        }
        if plan.layers != Layers::Reuse {
            let draws = prepass_draws(&self.regions, &t.layer_views.0, &plan.regions);
            let io = PrepassIo {
                draws: &draws,
                orthographic: plan.orthographic,
                layers: &t.layers,
                area: plan.area,
                bounds: match plan.layers {
                    Layers::DrawWithin(r) => Some(r),
                    _ => plan.bounds,
                },
            };
            pass("prepass", &|| self.prepass.record(ctx, cmd, &io));
            self.prepass_serial.set(self.prepass_serial.get() + 1);
        }
        let Some(r) = &plan.raycast else { return };
        let inputs = self.scene.raycast_inputs(&t.uniforms, &t.layers);
        let kept = self.kept.as_ref();
        let output = match plan.target {
            Target::Output => None,
            Target::Kept => kept.map(|k| &k.image),
            Target::Backdrop => kept.and_then(|k| k.backdrop.as_ref()),
        };
        let io = RaycastIo {
            inputs: &inputs,
            pieces: &r.pieces,
            output: output.unwrap_or(&t.output),
            stencil: t.stencil.as_ref(),
            area: plan.area,
            keep: output.is_some(),
            bounds: plan.bounds,
        };
        pass(raycast_label, &|| self.raycast.record(ctx, cmd, &io));
        if readback {
            pass("readback", &|| record_copy_to_host(ctx, cmd, &t.output, &t.readback));
        }
    }
}

/// Writes the frame's uniforms in the command stream, so that frames still
/// in flight keep theirs.
fn write_uniforms(ctx: &Context, cmd: vk::CommandBuffer, buffer: &Buffer, uniforms: &Uniforms) {
    let barrier = |src, dst| buffer_barrier(ctx, cmd, buffer.raw, src, dst);
    let read = (
        vk::PipelineStageFlags2::FRAGMENT_SHADER,
        vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::UNIFORM_READ,
    );
    let write = (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_WRITE);
    // The previous frame's raycast read these uniforms.
    barrier(read, write);
    unsafe {
        ctx.device.cmd_update_buffer(cmd, buffer.raw, 0, uniforms.frame.as_bytes());
        ctx.device.cmd_update_buffer(cmd, buffer.raw, LOOKS_OFFSET, uniforms.looks.as_bytes());
    }
    barrier(write, read);
}
