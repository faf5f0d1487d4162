//! GPU time per pass, from timestamp queries written at the start and end of each pass, where
//! the device has `Features::TIMESTAMP_QUERY`. Results arrive a frame or more later (the
//! readback is mapped asynchronously), so reading them never stalls the frame.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The timed passes, in frame order but the atmosphere's tables (which run first, listed after
/// the clouds). A pass that did not run in a frame (the light volume when
/// `performance.light_volume` is off, the voxelization when `debug.voxelize` is off, the
/// atmosphere's when it is off) reads 0.
pub const TIMED_PASSES: [&str; 7] = [
    "voxelize",
    "highlight",
    "mips",
    "grids (light, fog, physical)",
    "clouds (sky and billboards, or view march)",
    "atmosphere (its tables where due; before the others)",
    "aerial perspective and light shafts (after the grids)",
];

/// The index of the clouds in [`TIMED_PASSES`]: every frame draws them.
pub const CLOUDS: usize = 4;
/// The index of the grids (light and fog volumes, physical lighting's grids) in
/// [`TIMED_PASSES`].
pub const LIGHT_VOLUME: usize = 3;
/// The index of the atmosphere's tables in [`TIMED_PASSES`] (where due; they run first,
/// listed after the clouds; 0 where the atmosphere is off or no table is due).
pub const ATMOSPHERE: usize = 5;
/// The index of the aerial perspective volume and its light shafts in [`TIMED_PASSES`] (every
/// frame the atmosphere draws them, after the shadow maps).
pub const AERIAL: usize = 6;

/// GPU milliseconds of each of [`TIMED_PASSES`] in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimings {
    /// Milliseconds per pass, in the order of [`TIMED_PASSES`]; 0 for a pass that did not run.
    pub milliseconds: [f64; TIMED_PASSES.len()],
}

impl PassTimings {
    /// The sum over the passes.
    pub fn total(&self) -> f64 {
        self.milliseconds.iter().sum()
    }
}

/// Which part of a [`TIMED_PASSES`] entry a GPU pass is: the entry's timestamps go at the
/// beginning of its first pass and at the end of its last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Span {
    /// The entry is this one pass.
    Whole,
    /// The first of several passes.
    First,
    /// The last of several passes.
    Last,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Readback {
    /// Free to receive this frame's results.
    Idle,
    /// This frame's encoder copies the results into it.
    Copied,
    /// Waiting for the GPU and the mapping.
    Mapping,
}

/// The query set and buffers of the pass timestamps.
pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    state: Readback,
    written: [bool; TIMED_PASSES.len()],
    /// The passes whose timestamps the readback in flight holds.
    copied: [bool; TIMED_PASSES.len()],
    nanoseconds_per_tick: f64,
    latest: Arc<Mutex<Option<PassTimings>>>,
    /// Set by the mapping callback once the readback buffer is unmapped again.
    readback_done: Arc<AtomicBool>,
}

const QUERY_COUNT: u32 = 2 * TIMED_PASSES.len() as u32;
/// Each pass's two timestamps are resolved on their own, at an aligned offset.
const RESOLVE_STRIDE: u64 = wgpu::QUERY_RESOLVE_BUFFER_ALIGNMENT;

impl GpuTimer {
    /// A timer, or `None` where the device has no timestamp queries.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Option<Self> {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let buffer = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        Some(Self {
            queries: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("GpuTimer::queries"),
                ty: wgpu::QueryType::Timestamp,
                count: QUERY_COUNT,
            }),
            resolve: buffer(
                "GpuTimer::resolve",
                RESOLVE_STRIDE * TIMED_PASSES.len() as u64,
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "GpuTimer::readback",
                u64::from(QUERY_COUNT) * 8,
                wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            ),
            copied: [false; TIMED_PASSES.len()],
            state: Readback::Idle,
            written: [false; TIMED_PASSES.len()],
            nanoseconds_per_tick: f64::from(queue.get_timestamp_period()),
            latest: Arc::new(Mutex::new(None)),
            readback_done: Arc::new(AtomicBool::new(false)),
        })
    }

    /// Starts a frame: no pass has written its timestamps yet, and a finished readback frees
    /// the buffer for this frame.
    pub fn begin_frame(&mut self) {
        self.written = [false; TIMED_PASSES.len()];
        if self.state == Readback::Mapping && self.readback_done.load(Ordering::Acquire) {
            self.state = Readback::Idle;
        }
    }

    /// The (beginning, end) query indices a GPU pass of [`TIMED_PASSES`] entry `index`
    /// writes, for the part `span` of that entry it is.
    fn write_indices(&mut self, index: usize, span: Span) -> (Option<u32>, Option<u32>) {
        let (begin, end) = match span {
            Span::Whole => (true, true),
            Span::First => (true, false),
            Span::Last => (false, true),
        };
        // The entry counts as timed once its last pass writes its end.
        self.written[index] |= end;
        (
            begin.then_some(2 * index as u32),
            end.then_some(2 * index as u32 + 1),
        )
    }

    /// The timestamp writes of a render pass that is `span` of entry `index`.
    pub fn render_pass(
        &mut self,
        index: usize,
        span: Span,
    ) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let (beginning_of_pass_write_index, end_of_pass_write_index) =
            self.write_indices(index, span);
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index,
            end_of_pass_write_index,
        })
    }

    /// The timestamp writes of a compute pass that is `span` of entry `index`.
    pub fn compute_pass(
        &mut self,
        index: usize,
        span: Span,
    ) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let (beginning_of_pass_write_index, end_of_pass_write_index) =
            self.write_indices(index, span);
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index,
            end_of_pass_write_index,
        })
    }

    /// Ends a frame: resolves the timestamps of the passes that ran into the readback buffer
    /// when it is free. (Only written queries are resolved: a Vulkan copy of an unwritten query
    /// waits for it forever.)
    pub fn end_frame(&mut self, encoder: &mut wgpu::CommandEncoder) {
        if self.state != Readback::Idle || !self.written[CLOUDS] {
            return;
        }
        for (index, _) in self.written.iter().enumerate().filter(|(_, w)| **w) {
            let first = 2 * index as u32;
            let offset = RESOLVE_STRIDE * index as u64;
            encoder.resolve_query_set(&self.queries, first..first + 2, &self.resolve, offset);
            encoder.copy_buffer_to_buffer(
                &self.resolve,
                offset,
                &self.readback,
                16 * index as u64,
                16,
            );
        }
        self.copied = self.written;
        self.state = Readback::Copied;
    }

    /// After the frame's commands were submitted: starts reading the results back.
    pub fn after_submit(&mut self) {
        if self.state != Readback::Copied {
            return;
        }
        self.state = Readback::Mapping;
        let latest = Arc::clone(&self.latest);
        let done = Arc::clone(&self.readback_done);
        done.store(false, Ordering::Release);
        let readback = self.readback.clone();
        let period = self.nanoseconds_per_tick;
        let copied = self.copied;
        self.readback
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |result| {
                if result.is_ok() {
                    if let Ok(range) = readback.slice(..).get_mapped_range() {
                        let ticks: &[u64] = bytemuck::cast_slice(&range);
                        let mut timings = PassTimings::default();
                        for (i, ms) in timings.milliseconds.iter_mut().enumerate() {
                            if !copied[i] {
                                continue;
                            }
                            let elapsed = ticks[2 * i + 1].saturating_sub(ticks[2 * i]);
                            *ms = elapsed as f64 * period / 1e6;
                        }
                        if let Ok(mut slot) = latest.lock() {
                            *slot = Some(timings);
                        }
                    }
                    readback.unmap();
                }
                done.store(true, Ordering::Release);
            });
    }

    /// The most recent timings read back, if any.
    pub fn latest(&self) -> Option<PassTimings> {
        self.latest.lock().ok().and_then(|slot| *slot)
    }
}
