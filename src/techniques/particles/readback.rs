//! What the particle systems drew, read back after a frame (`mappa explain`, the page's
//! pixel probe), and their fixed steps run without drawing (tests, `mappa bench`).

use super::gpu::ParticleRenderer;
use super::stage::ParticleSystems;
use crate::error::Result;
use crate::gpu::GpuContext;

/// One particle system's slots as the frame drew them (read back after it).
#[derive(Debug, Clone)]
pub struct ParticleState {
    /// Its index in `SceneData::particles`.
    pub system: usize,
    /// Every slot.
    pub particles: Vec<super::Particle>,
    /// The back-to-front order the draw read (alpha systems).
    pub order: Option<Vec<u32>>,
}

/// The particle systems' slots and draw orders copied after a frame, to be mapped
/// ([`ParticleSystems::read_states`] at once, the page asynchronously) and read
/// ([`PendingParticles::finish`]).
#[derive(Default)]
pub struct PendingParticles {
    systems: Vec<StagedSystem>,
}

/// One system's copies: its index, its slots' buffer and byte count, its order's.
struct StagedSystem {
    system: usize,
    slots: (wgpu::Buffer, u64),
    order: Option<(wgpu::Buffer, u64)>,
}

impl PendingParticles {
    /// The buffers to map, in the order [`PendingParticles::finish`] takes their bytes.
    pub fn buffers(&self) -> Vec<&wgpu::Buffer> {
        self.systems
            .iter()
            .flat_map(|s| std::iter::once(&s.slots.0).chain(s.order.iter().map(|o| &o.0)))
            .collect()
    }

    /// The states from the mapped buffers' bytes (as [`PendingParticles::buffers`] lists
    /// them); a system whose bytes are missing is left out.
    pub fn finish(&self, bytes: &[Vec<u8>]) -> Vec<ParticleState> {
        let mut bytes = bytes.iter();
        let mut take = |size: u64| {
            bytes
                .next()
                .filter(|b| b.len() as u64 >= size)
                .map(|b| &b[..size as usize])
        };
        let mut states = Vec::new();
        for staged in &self.systems {
            // Both taken before either is checked, so the next system's bytes stay its own.
            let particles = take(staged.slots.1);
            let order = staged.order.as_ref().map(|(_, size)| take(*size));
            let order = match order {
                None => None,
                Some(Some(order)) => Some(bytemuck::pod_collect_to_vec(order)),
                Some(None) => continue,
            };
            let Some(particles) = particles else {
                continue;
            };
            states.push(ParticleState {
                system: staged.system,
                particles: bytemuck::pod_collect_to_vec(particles),
                order,
            });
        }
        states
    }
}

impl ParticleSystems {
    /// Copies the slots and draw order of each visible system with at most `max_slots`
    /// slots, as the last frame drew them, into mappable buffers.
    pub fn submit_reads(&self, gpu: &GpuContext, max_slots: u32) -> PendingParticles {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("particle state readback encoder"),
            });
        let systems = self
            .systems
            .iter()
            .enumerate()
            .filter(|(_, p)| p.system.visible && p.system.capacity <= max_slots)
            .map(|(system, p)| {
                let (slots, order) = p.copy_state(gpu, &mut encoder);
                StagedSystem {
                    system,
                    slots,
                    order,
                }
            })
            .collect();
        gpu.queue.submit([encoder.finish()]);
        PendingParticles { systems }
    }

    /// The slots and draw order of each visible system with at most `max_slots` slots, as
    /// the last frame drew them.
    pub fn read_states(&self, gpu: &GpuContext, max_slots: u32) -> Result<Vec<ParticleState>> {
        let pending = self.submit_reads(gpu, max_slots);
        let bytes = pending
            .buffers()
            .into_iter()
            .map(|b| crate::gpu::map_read(gpu, b))
            .collect::<Result<Vec<_>>>()?;
        Ok(pending.finish(&bytes))
    }

    /// Runs every system to `steps` fixed steps (from the start when it is already past
    /// them) without drawing; a frame does the same for its time
    /// ([`crate::frame::stage::StageParticipant::advance`]).
    pub fn step_to(
        &mut self,
        gpu: &GpuContext,
        renderer: &ParticleRenderer,
        steps: u64,
    ) -> Result<()> {
        for p in &mut self.systems {
            p.advance_to(gpu, renderer, steps);
        }
        gpu.check_validation()
    }
}
