//! The light the clouds of a sky scatter onto each other (physical lighting with the photons,
//! docs/PHYSICAL.md, "Light between clouds"): each cloud whose lighting grid is made traces a
//! small batch of photons of its own (`appearance` in physical_photons.wgsl) that adds to its
//! record, one a slot of the pool, what light leaves it toward each of six direction bins
//! (the faces of a cube) and how much of the sky behind it shows through. Then each cloud's
//! estimate reads the others' records: a sky photon whose way back meets another cloud's box
//! brings that cloud's light (its mean over the box's outline, seen along the photon) and the
//! sky's light through it, in place of the sky's. One bounce between clouds: a record is lit
//! by the sun and the sky only. A cloud alone reads none, and lights as it did before.

use crate::passes::physical_photons::PhysicalPhotons;
use glam::Vec3;

/// The sums of a cloud's record (i32, physical_photons.wgsl's `LIGHT_RECORD_SUMS`).
pub(crate) const RECORD_SUMS: u64 = 32;
/// Bytes of the neighbours' list before its clouds, and of each cloud in it.
const LIST_HEADER: u64 = 16;
const LIST_ENTRY: u64 = 32;

/// The records and the list of the clouds that read them, bound for the photons (group 2).
pub(crate) struct CloudLight {
    records: wgpu::Buffer,
    list: wgpu::Buffer,
    /// Slots the records hold, and clouds the list holds.
    capacity: usize,
    pub(crate) bind_group: wgpu::BindGroup,
}

/// A cloud of this frame with a record: its slot and its box in world units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Neighbour {
    pub(crate) slot: usize,
    pub(crate) low: Vec3,
    pub(crate) high: Vec3,
}

impl CloudLight {
    pub(crate) fn new(device: &wgpu::Device, photons: &PhysicalPhotons, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        let records = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("CloudLight::records"),
            size: capacity as u64 * RECORD_SUMS * 4,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let list = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("CloudLight::list"),
            size: LIST_HEADER + capacity as u64 * LIST_ENTRY,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = photons.bind_cloud_light(device, &records, &list);
        Self {
            records,
            list,
            capacity,
            bind_group,
        }
    }

    /// Bytes on the GPU.
    pub(crate) fn gpu_bytes(&self) -> u64 {
        self.records.size() + self.list.size()
    }

    /// Makes room for records of `slots` slots: a larger buffer where they do not fit (the
    /// records start anew there: until a cloud traces its own again, its neighbours see the
    /// sky through it).
    pub(crate) fn hold(&mut self, device: &wgpu::Device, photons: &PhysicalPhotons, slots: usize) {
        if slots > self.capacity {
            *self = Self::new(device, photons, slots.next_power_of_two());
        }
    }

    /// Writes this frame's list of the clouds with a record (`neighbours`, their slots held:
    /// [`CloudLight::holds`]): with fewer than two, an empty one (nothing lights another).
    /// Returns whether the clouds light each other this frame.
    pub(crate) fn write_list(&self, queue: &wgpu::Queue, neighbours: &[Neighbour]) -> bool {
        let lit = neighbours.len() >= 2;
        let count = if lit { neighbours.len() } else { 0 };
        let mut bytes = Vec::with_capacity((LIST_HEADER + count as u64 * LIST_ENTRY) as usize);
        bytes.extend_from_slice(bytemuck::cast_slice(&[count as u32, 0, 0, 0]));
        for n in neighbours.iter().take(count) {
            let entry = [
                n.low.x,
                n.low.y,
                n.low.z,
                n.slot as f32,
                n.high.x,
                n.high.y,
                n.high.z,
                0.0,
            ];
            bytes.extend_from_slice(bytemuck::cast_slice(&entry));
        }
        queue.write_buffer(&self.list, 0, &bytes);
        lit
    }

    /// Whether `slot` has a record here.
    pub(crate) fn holds(&self, slot: usize) -> bool {
        slot < self.capacity
    }

    /// Clears `slot`'s record, before its cloud traces it anew.
    pub(crate) fn clear_record(&self, encoder: &mut wgpu::CommandEncoder, slot: usize) {
        let size = RECORD_SUMS * 4;
        encoder.clear_buffer(&self.records, slot as u64 * size, Some(size));
    }
}
