//! GPU timestamp queries around passes, read back as per-pass durations.
//! Recording takes `&self` (the labels sit in a cell), so a recording that
//! borrows the renderer's resources can be timed by it.

use std::cell::RefCell;

use ash::vk;

use super::context::Context;
use super::error::{check, GpuError};

/// GPU time of one pass, in milliseconds.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTime {
    pub pass: &'static str,
    pub ms: f64,
}

/// A query pool with a begin and an end query per pass.
pub struct Timestamps {
    pool: vk::QueryPool,
    capacity: u32,
    labels: RefCell<Vec<&'static str>>,
    enabled: bool,
}

impl Timestamps {
    pub fn new(ctx: &Context, name: &str, passes: u32) -> Result<Self, GpuError> {
        let capacity = passes * 2;
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        let pool = check("vkCreateQueryPool", unsafe { ctx.device.create_query_pool(&info, None) })?;
        ctx.name(pool, name);
        Ok(Timestamps { pool, capacity, labels: RefCell::default(), enabled: ctx.caps.timestamps })
    }

    /// Starts a new frame's recording.
    pub fn reset(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        self.labels.borrow_mut().clear();
        unsafe { ctx.device.cmd_reset_query_pool(cmd, self.pool, 0, self.capacity) };
    }

    pub fn begin(&self, ctx: &Context, cmd: vk::CommandBuffer, pass: &'static str) {
        let mut labels = self.labels.borrow_mut();
        let i = labels.len() as u32 * 2;
        if !self.enabled || i + 1 >= self.capacity {
            return;
        }
        labels.push(pass);
        unsafe { ctx.device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::TOP_OF_PIPE, self.pool, i) };
    }

    pub fn end(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        let labels = self.labels.borrow();
        if !self.enabled || labels.is_empty() {
            return;
        }
        let i = labels.len() as u32 * 2 - 1;
        unsafe { ctx.device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::BOTTOM_OF_PIPE, self.pool, i) };
    }

    /// Reads the durations of the frame just waited for.
    pub fn read(&self, ctx: &Context) -> Result<Vec<PassTime>, GpuError> {
        let labels = self.labels.borrow();
        if labels.is_empty() {
            return Ok(Vec::new());
        }
        let mut data = vec![0u64; labels.len() * 2];
        check("vkGetQueryPoolResults", unsafe {
            ctx.device.get_query_pool_results(
                self.pool,
                0,
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        })?;
        let period = ctx.caps.timestamp_period_ns;
        Ok(labels
            .iter()
            .enumerate()
            .map(|(i, &pass)| {
                let ticks = data[2 * i + 1].saturating_sub(data[2 * i]);
                PassTime { pass, ms: ticks as f64 * period * 1e-6 }
            })
            .collect())
    }

    pub fn destroy(self, ctx: &Context) {
        unsafe { ctx.device.destroy_query_pool(self.pool, None) };
    }
}
