//! Particle systems (techniques.md §10): many small view-plane-aligned billboards animated on the GPU.
//!
//! Every particle has a position, a velocity, an age and a lifetime; its colour, size and
//! rotation are functions of its age (gradients over life, a spin rate). One fixed time
//! step `dt` advances a particle by semi-implicit Euler:
//!
//! ```text
//! a     = g + k_drag (w − v) + a_attractor(p) + s · curl(p, t) + a_neighbours(p)
//! v'    = v + a·dt
//! p'    = p + v'·dt
//! age'  = age + dt            (dead once age' ≥ lifetime)
//! ```
//!
//! `g` is gravity, `w` the wind (the air's velocity: drag pulls the particle's velocity
//! towards it), the attractor pulls with `strength · d / (|d|² + ε²)^{3/2}`, `curl` is a
//! divergence-free trigonometric field (each component independent of its own coordinate,
//! so it swirls without sources or sinks), and the neighbour rule is a separation force
//! `k (1 − d/h) (pᵢ − pⱼ)/d` summed over the particles closer than `h` (the slide's
//! "functions of neighbouring particles"). On the GPU the neighbours come from a uniform
//! grid hashed into a table and built every step by a counting sort; each contribution is
//! summed in 1/4096 fixed point, so the sum does not depend on the order the grid lists
//! the neighbours in, and the frames are identical run after run.
//!
//! Emission: the new particles of a step fill the ring of slots after a cursor
//! ([`emission_at`]), and only slots whose particle is dead take one, so a system never holds
//! more than its capacity. [`ParticleSystem::validate`] refuses rates and bursts that would
//! need more slots than that. Random numbers come from a PCG hash of (seed, slot, step), so
//! the CPU reference ([`CpuParticles`]) and the compute shader (`simulate.wgsl`) draw the
//! same numbers, and the same seed gives the same frames.
//!
//! Limits: particles do not collide with the scene; the alpha-blended systems are sorted
//! back to front for the main camera only (a mirror or probe sees them in that order).

pub mod gpu;
pub mod readback;
pub mod stage;

use glam::{Vec3, Vec4};
use serde::Deserialize;

pub use gpu::{GpuParticles, ParticleRenderer, QuadCorners};

/// Emitters per system.
pub const MAX_EMITTERS: usize = 4;
/// Stops of a colour or size gradient.
pub const MAX_STOPS: usize = 4;
/// Most particles in one system (32 bytes each: 1M fits in one storage binding of 32 MiB).
pub const MAX_CAPACITY: u32 = 4_000_000;
/// Most fixed steps simulated for one frame (the simulation steps from where it is, or
/// from 0, to a frame's time): 100 000 steps are 27 minutes at 60 steps a second.
pub const MAX_SIMULATION_STEPS: u64 = 100_000;
/// The most particle visits ([`ParticleSystem::work_per_step`] × steps) one frame may need
/// to reach its time: lavapipe on two cores runs about 25 million a second, so this takes
/// about 24 s (docs/scene-format.md,
/// "Untrusted files and limits").
pub const MAX_SIMULATION_WORK: f64 = 6.0e8;
/// The neighbour grid's cost a slot and step, in particle visits: 100,000 slots take
/// 90 ms a step on lavapipe (two cores) against 40 ns a particle for a plain update.
pub const NEIGHBOUR_GRID_VISITS: f64 = 24.0;
/// Fixed-point scale of the neighbour accumulation (1/4096).
pub const NEIGHBOUR_SCALE: f32 = 4096.0;

/// Where an emitter puts new particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EmitterShape {
    /// At its position.
    #[default]
    Point,
    /// Uniformly in a ball of `radius`.
    Sphere,
    /// Along the sampled direction, up to `radius` from the apex (a solid cone of half-angle
    /// `angle`).
    Cone,
    /// Uniformly in a box of half extents `half_size`.
    Box,
    /// Uniformly on a disc of `radius` perpendicular to `direction`.
    Disc,
}

impl EmitterShape {
    fn code(self) -> u32 {
        match self {
            EmitterShape::Point => 0,
            EmitterShape::Sphere => 1,
            EmitterShape::Cone => 2,
            EmitterShape::Box => 3,
            EmitterShape::Disc => 4,
        }
    }
}

/// `count` particles at once, at `time` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Burst {
    /// Seconds from the start.
    pub time: f32,
    /// Particles emitted.
    pub count: u32,
}

/// One emitter of a system.
#[derive(Debug, Clone, PartialEq)]
pub struct Emitter {
    /// Shape of the emission region.
    pub shape: EmitterShape,
    /// Centre (apex of a cone).
    pub position: Vec3,
    /// Main direction of the initial velocity (normal of a disc, axis of a cone); unit.
    pub direction: Vec3,
    /// Half-angle in degrees of the cone the initial velocity is drawn in (180 = any).
    pub angle: f32,
    /// Radius of a sphere, disc or cone.
    pub radius: f32,
    /// Half extents of a box.
    pub half_size: Vec3,
    /// Initial speed range.
    pub speed: [f32; 2],
    /// Lifetime range in seconds.
    pub lifetime: [f32; 2],
    /// Continuous rate, particles per second.
    pub rate: f32,
    /// Bursts.
    pub bursts: Vec<Burst>,
}

impl Default for Emitter {
    fn default() -> Self {
        Emitter {
            shape: EmitterShape::Point,
            position: Vec3::ZERO,
            direction: Vec3::Y,
            angle: 180.0,
            radius: 0.0,
            half_size: Vec3::ZERO,
            speed: [1.0, 1.0],
            lifetime: [1.0, 1.0],
            rate: 0.0,
            bursts: Vec::new(),
        }
    }
}

impl Emitter {
    /// The world size spanned by each of the three uniform numbers [`spawn`] maps to a point
    /// of the shape (what [`stratified_unit_cube`] cuts by): a box's sides; a sphere's
    /// diameter (z), a circle at three quarters of its radius (angle) and its radius; a
    /// disc's radius and a circle at 0.7 of it; a cone's radius (distance along the
    /// direction); nothing for a point.
    pub fn stratum_extents(&self) -> Vec3 {
        let r = self.radius;
        let tau = std::f32::consts::TAU;
        match self.shape {
            EmitterShape::Point => Vec3::ZERO,
            EmitterShape::Sphere => Vec3::new(2.0 * r, 0.75 * tau * r, r),
            EmitterShape::Cone => Vec3::new(r, 0.0, 0.0),
            EmitterShape::Box => self.half_size * 2.0,
            EmitterShape::Disc => Vec3::new(r, 0.7 * tau * r, 0.0),
        }
    }

    /// An orthonormal frame `(e1, e2, direction)` around the direction.
    pub fn frame(&self) -> (Vec3, Vec3, Vec3) {
        let axis = self.direction.normalize_or(Vec3::Y);
        let helper = if axis.y.abs() < 0.99 {
            Vec3::Y
        } else {
            Vec3::X
        };
        let e1 = axis.cross(helper).normalize();
        (e1, axis.cross(e1), axis)
    }
}

/// A point that pulls (strength > 0) or pushes (< 0) particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attractor {
    /// Where it is.
    pub position: Vec3,
    /// `a = strength · d / (|d|² + ε²)^{3/2}`.
    pub strength: f32,
}

/// Softening length ε of the attractor.
pub const ATTRACTOR_SOFTENING: f32 = 0.5;

/// Curl-noise turbulence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turbulence {
    /// Acceleration scale.
    pub strength: f32,
    /// Spatial frequency (1 / metres).
    pub frequency: f32,
    /// How fast the field changes (radians per second of its phases).
    pub speed: f32,
}

/// Forces on every particle of a system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// Constant acceleration.
    pub gravity: Vec3,
    /// Drag coefficient (1/s) pulling the velocity towards the wind.
    pub drag: f32,
    /// The air's velocity.
    pub wind: Vec3,
    /// Optional point attractor.
    pub attractor: Option<Attractor>,
    /// Optional curl-noise turbulence.
    pub turbulence: Option<Turbulence>,
}

impl Default for Forces {
    fn default() -> Self {
        Forces {
            gravity: Vec3::new(0.0, -9.81, 0.0),
            drag: 0.0,
            wind: Vec3::ZERO,
            attractor: None,
            turbulence: None,
        }
    }
}

/// Separation between neighbours: `k (1 − d/h) (pᵢ − pⱼ)/d` for `d < h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourRule {
    /// Interaction radius `h` (also the grid's cell size).
    pub radius: f32,
    /// Strength `k` (an acceleration).
    pub strength: f32,
}

/// How particles combine with the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ParticleBlend {
    /// `dst + α·src`, order-independent (fire, sparks).
    #[default]
    Additive,
    /// `α·src + (1 − α)·dst`, sorted back to front on the GPU (smoke).
    Alpha,
}

/// A particle system, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleSystem {
    /// Name (labels and messages).
    pub name: String,
    /// Slots; the most particles alive at once.
    pub capacity: u32,
    /// Random seed.
    pub seed: u32,
    /// Fixed time step in seconds.
    pub time_step: f32,
    /// 1 to [`MAX_EMITTERS`] emitters.
    pub emitters: Vec<Emitter>,
    /// Forces.
    pub forces: Forces,
    /// Optional neighbour rule.
    pub neighbours: Option<NeighbourRule>,
    /// Colour (linear RGBA) over life: `(t, colour)` stops, `t` in [0, 1] increasing.
    pub color: Vec<(f32, Vec4)>,
    /// Size (world units) over life.
    pub size: Vec<(f32, f32)>,
    /// Rotation rate in radians per second (each particle starts at its own angle).
    pub spin: f32,
    /// Blending.
    pub blend: ParticleBlend,
    /// Index into the scene's textures (the sprite).
    pub texture: usize,
    /// Draw the soft disc `α = (1 − r²)²` computed in the shader instead of sampling
    /// `texture` (same look, no texture fetch).
    pub disc: bool,
    /// Soft particles: fade over this distance in front of the scene's depth (0 = off).
    pub soft: f32,
    /// Drawn (false: simulated only).
    pub visible: bool,
}

impl Default for ParticleSystem {
    fn default() -> Self {
        ParticleSystem {
            name: "particles".into(),
            capacity: 1024,
            seed: 1,
            time_step: 1.0 / 60.0,
            emitters: vec![Emitter::default()],
            forces: Forces::default(),
            neighbours: None,
            color: vec![(0.0, Vec4::ONE), (1.0, Vec4::new(1.0, 1.0, 1.0, 0.0))],
            size: vec![(0.0, 0.1), (1.0, 0.1)],
            spin: 0.0,
            blend: ParticleBlend::Additive,
            texture: 0,
            disc: false,
            soft: 0.0,
            visible: true,
        }
    }
}

/// Time steps per second at most (and at least 1).
const MAX_STEPS_PER_SECOND: f32 = 10_000.0;

impl ParticleSystem {
    /// The most particles that can be alive at once under the emitters' rates and bursts:
    /// `Σ ⌈rate · (max lifetime + 2 dt)⌉ + Σ bursts`.
    pub fn slots_needed(&self) -> u64 {
        let dt = self.time_step as f64;
        self.emitters
            .iter()
            .map(|e| {
                let life = e.lifetime[1] as f64 + 2.0 * dt;
                let continuous = (e.rate as f64 * life).ceil().max(0.0) as u64;
                continuous + e.bursts.iter().map(|b| b.count as u64).sum::<u64>()
            })
            .sum()
    }

    /// An estimate of the work of one simulation step, in particle visits (one visit: one
    /// particle's update): every live particle is updated once; with a neighbour rule the
    /// grid is rebuilt over every slot (clear, count, scan, scatter: measured on lavapipe
    /// at [`NEIGHBOUR_GRID_VISITS`] visits a slot) and each live particle scans the
    /// particles of the 27 grid cells around it. The live count is `N = min(capacity,
    /// slots_needed)`; the scan is `N · min(N, N · 27h³ / V)`, with `V` the box the
    /// particles can reach (every emitter's region grown on each side by its fastest speed
    /// times its longest life, each side at least one cell `h`). Forces that gather the
    /// particles (an attractor) can make the real scan longer: this bounds the typical
    /// case, not every one.
    pub fn work_per_step(&self) -> f64 {
        let live = (self.capacity as f64).min(self.slots_needed() as f64);
        let Some(rule) = self.neighbours else {
            return live;
        };
        let h = rule.radius as f64;
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for e in &self.emitters {
            let reach = e.speed[0].abs().max(e.speed[1].abs()) * e.lifetime[1];
            let half = Vec3::splat(e.radius).max(e.half_size) + Vec3::splat(reach);
            lo = lo.min(e.position - half);
            hi = hi.max(e.position + half);
        }
        let volume: f64 = (hi - lo)
            .to_array()
            .iter()
            .map(|side| (*side as f64).max(h))
            .product();
        let per_particle = (live * 27.0 * h.powi(3) / volume).clamp(1.0, live);
        live + self.capacity as f64 * NEIGHBOUR_GRID_VISITS + live * per_particle
    }

    /// Checks the settings; the message names the field and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        if self.capacity == 0 || self.capacity > MAX_CAPACITY {
            return Err(format!(
                "capacity: expected 1..={MAX_CAPACITY}, got {}",
                self.capacity
            ));
        }
        let dt = self.time_step;
        if !(1.0 / MAX_STEPS_PER_SECOND..=1.0).contains(&dt) {
            return Err(format!(
                "time_step: expected seconds in [0.0001, 1], got {dt}"
            ));
        }
        if self.emitters.is_empty() || self.emitters.len() > MAX_EMITTERS {
            return Err(format!(
                "emitters: expected 1 to {MAX_EMITTERS} emitters, got {}",
                self.emitters.len()
            ));
        }
        for (k, e) in self.emitters.iter().enumerate() {
            let field = format!("emitters[{k}]");
            let numbers = [
                e.position.to_array().as_slice(),
                &e.direction.to_array(),
                &e.half_size.to_array(),
                &e.speed,
                &e.lifetime,
                &[e.angle, e.radius, e.rate],
            ]
            .concat();
            if numbers.iter().any(|v| !v.is_finite()) {
                return Err(format!("{field}: expected finite numbers"));
            }
            if e.direction.length() < 1e-6 {
                return Err(format!("{field}.direction: expected a non-zero vector"));
            }
            if !(e.lifetime[0] > 0.0 && e.lifetime[0] <= e.lifetime[1]) {
                return Err(format!(
                    "{field}.lifetime: expected [min, max] seconds with 0 < min <= max, got {:?}",
                    e.lifetime
                ));
            }
            if e.speed[0] > e.speed[1] {
                return Err(format!(
                    "{field}.speed: expected [min, max] with min <= max, got {:?}",
                    e.speed
                ));
            }
            if e.rate < 0.0 || e.radius < 0.0 || e.half_size.min_element() < 0.0 {
                return Err(format!("{field}: rate, radius and half_size must be >= 0"));
            }
            if !(0.0..=180.0).contains(&e.angle) {
                return Err(format!(
                    "{field}.angle: expected degrees in [0, 180], got {}",
                    e.angle
                ));
            }
            if let Some(b) = e
                .bursts
                .iter()
                .find(|b| !(b.time.is_finite() && b.time >= 0.0))
            {
                return Err(format!(
                    "{field}.bursts: expected a time >= 0 seconds, got {}",
                    b.time
                ));
            }
        }
        let needed = self.slots_needed();
        if needed > self.capacity as u64 {
            return Err(format!(
                "capacity: the emitters can have {needed} particles alive at once (rate × longest \
                 lifetime + bursts) but capacity is {}; raise capacity to at least {needed} or lower \
                 the rate",
                self.capacity
            ));
        }
        let stops_ok = |ts: &[f32]| {
            !ts.is_empty()
                && ts.len() <= MAX_STOPS
                && ts.iter().all(|t| (0.0..=1.0).contains(t))
                && ts.windows(2).all(|w| w[0] <= w[1])
        };
        let color_t: Vec<f32> = self.color.iter().map(|s| s.0).collect();
        if !stops_ok(&color_t) || self.color.iter().any(|s| !s.1.is_finite()) {
            return Err(format!(
                "color: expected 1 to {MAX_STOPS} stops [t, r, g, b, a] with t in [0, 1] increasing"
            ));
        }
        let size_t: Vec<f32> = self.size.iter().map(|s| s.0).collect();
        if !stops_ok(&size_t) || self.size.iter().any(|s| !(s.1.is_finite() && s.1 >= 0.0)) {
            return Err(format!(
                "size: expected 1 to {MAX_STOPS} stops [t, size] with t in [0, 1] increasing and size >= 0"
            ));
        }
        if let Some(n) = self.neighbours
            && !(n.radius > 0.0 && n.radius.is_finite() && n.strength.is_finite())
        {
            return Err(format!(
                "neighbours.radius: expected a distance > 0, got {}",
                n.radius
            ));
        }
        let f = &self.forces;
        let mut numbers = vec![f.drag, f.gravity.x, f.gravity.y, f.gravity.z];
        numbers.extend(f.wind.to_array());
        if let Some(a) = f.attractor {
            numbers.extend(a.position.to_array());
            numbers.push(a.strength);
        }
        if let Some(t) = f.turbulence {
            numbers.extend([t.strength, t.frequency, t.speed]);
        }
        if numbers.iter().any(|v| !v.is_finite()) || f.drag < 0.0 {
            return Err("forces: expected finite numbers and drag >= 0".into());
        }
        if !(self.soft.is_finite() && self.soft >= 0.0 && self.spin.is_finite()) {
            return Err("soft: expected a distance >= 0 (and spin a finite rate)".into());
        }
        Ok(())
    }

    /// Checks that reaching time `t` from step `from` (0: the start) takes at most
    /// [`MAX_SIMULATION_STEPS`] fixed steps and at most [`MAX_SIMULATION_WORK`] particle
    /// visits ([`ParticleSystem::work_per_step`], one step at least); the message says what
    /// was needed, the limit and the fields to change.
    pub fn check_steps(&self, from: u64, t: f32) -> Result<(), String> {
        check_seconds(t)?;
        let target = self.steps_at(t);
        let work = if target < from { target } else { target - from };
        if work > MAX_SIMULATION_STEPS {
            return Err(format!(
                "particle system {:?}: reaching t = {t} s takes {work} simulation steps of {} s; \
                 at most {MAX_SIMULATION_STEPS} are run at once (t <= {:.0} s from the start)",
                self.name,
                self.time_step,
                MAX_SIMULATION_STEPS as f64 * self.time_step as f64
            ));
        }
        // At least one step: a system whose single step is too much is refused even where
        // its first frame (t = 0) needs none, since every later frame needs one.
        let visits = work.max(1) as f64 * self.work_per_step();
        if visits > MAX_SIMULATION_WORK {
            let cause = if self.neighbours.is_some() {
                "lower capacity, neighbours.radius or the time"
            } else {
                "lower capacity or the time"
            };
            return Err(format!(
                "particle system {:?}: reaching t = {t} s takes {work} steps × about {:.3e} \
                 particle visits a step = {visits:.3e}; at most {MAX_SIMULATION_WORK:.0e} are \
                 run at once ({cause})",
                self.name,
                self.work_per_step()
            ));
        }
        Ok(())
    }

    /// The step a time `t` seconds falls in (steps run from 0; time `t` shows the state
    /// after `step_at(t)` steps).
    pub fn steps_at(&self, t: f32) -> u64 {
        if t <= 0.0 || !t.is_finite() {
            return 0;
        }
        (t as f64 / self.time_step as f64 + 1e-4).floor() as u64
    }
}

/// Checks that `t` is a time a frame can be shown at: finite seconds >= 0.
pub fn check_seconds(t: f32) -> Result<(), String> {
    if t.is_finite() && t >= 0.0 {
        Ok(())
    } else {
        Err(format!("expected a time of seconds >= 0, got {t}"))
    }
}

/// One particle as stored on the GPU (32 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Particle {
    /// World position.
    pub position: [f32; 3],
    /// Seconds since it was emitted.
    pub age: f32,
    /// World velocity.
    pub velocity: [f32; 3],
    /// Seconds it lives (a never-used slot has 0).
    pub lifetime: f32,
}

impl Particle {
    /// Alive while `age < lifetime`.
    pub fn alive(&self) -> bool {
        self.age < self.lifetime
    }
}

/// What a step emits: the new particles go to slots `cursor, cursor + 1, …` (mod capacity);
/// emitter `e`'s take the `first[e]..first[e + 1]` part of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Emission {
    /// First slot.
    pub cursor: u32,
    /// Exclusive prefix sums of the emitters' counts.
    pub first: [u32; MAX_EMITTERS],
    /// New particles in this step.
    pub total: u32,
}

/// Particles emitter `e` emits in steps `0..step` (continuous rate plus bursts).
fn emitted_before(e: &Emitter, dt: f32, step: u64) -> u64 {
    // A thousandth of a particle of slack absorbs dt not being exact in binary (0.01).
    let continuous = (step as f64 * e.rate as f64 * dt as f64 + 1e-3).floor() as u64;
    let bursts: u64 = e
        .bursts
        .iter()
        .filter(|b| burst_step(b, dt) < step)
        .map(|b| b.count as u64)
        .sum();
    continuous + bursts
}

/// The step a burst fires in.
fn burst_step(b: &Burst, dt: f32) -> u64 {
    (b.time as f64 / dt as f64 + 1e-4).floor().max(0.0) as u64
}

/// The emission of `step` (the same on the CPU and the GPU: the GPU receives it).
pub fn emission_at(system: &ParticleSystem, step: u64) -> Emission {
    let dt = system.time_step;
    let capacity = system.capacity.max(1) as u64;
    let before: u64 = system
        .emitters
        .iter()
        .map(|e| emitted_before(e, dt, step))
        .sum();
    let mut first = [0u32; MAX_EMITTERS];
    let mut total = 0u64;
    for (k, e) in system.emitters.iter().enumerate().take(MAX_EMITTERS) {
        first[k] = total.min(capacity) as u32;
        total += emitted_before(e, dt, step + 1) - emitted_before(e, dt, step);
    }
    for f in first.iter_mut().skip(system.emitters.len()) {
        *f = total.min(capacity) as u32;
    }
    Emission {
        cursor: (before % capacity) as u32,
        first,
        total: total.min(capacity) as u32,
    }
}

/// PCG hash (Jarzynski & Olano 2020), the generator both sides use.
pub fn pcg(v: u32) -> u32 {
    let state = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// The random stream of slot `slot` at step `step`.
#[derive(Debug, Clone, Copy)]
pub struct Rng(u32);

impl Rng {
    /// Seeds from (seed, slot, step).
    pub fn new(seed: u32, slot: u32, step: u32) -> Self {
        Rng(pcg(seed ^ pcg(slot ^ pcg(step))))
    }

    /// A number in [0, 1) with 24 random bits.
    pub fn next_f32(&mut self) -> f32 {
        self.0 = pcg(self.0);
        (self.0 >> 8) as f32 * (1.0 / 16_777_216.0)
    }
}

/// A direction in the cone of half-angle `angle` (radians) about `axis` of the frame
/// `(e1, e2, axis)`: `cos θ = 1 − u(1 − cos angle)`, `φ = 2πv`.
pub fn cone_direction(frame: (Vec3, Vec3, Vec3), cos_angle: f32, rng: &mut Rng) -> Vec3 {
    let cos_t = 1.0 - rng.next_f32() * (1.0 - cos_angle);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * rng.next_f32();
    frame.0 * (sin_t * phi.cos()) + frame.1 * (sin_t * phi.sin()) + frame.2 * cos_t
}

/// Bits of the cell index [`stratified_unit_cube`] cuts the unit cube into: 2^21 cells.
pub const STRATUM_BITS: u32 = 21;
const STRATUM_CELLS: u32 = 1 << STRATUM_BITS;

/// `floor(i · 2^21 / n)` in 32-bit arithmetic, as the shader computes it (`n < 2^21`).
fn curve_start(i: u32, n: u32) -> u32 {
    let high = i << 11;
    ((high / n) << 10) + (((high % n) << 10) / n)
}

/// The cell `cell` of the unit cube cut in halves 21 times, each time across the axis whose
/// side is longest in world units (`extents`, ties to the lower axis; an axis of extent 0
/// is never cut): its integer coordinates and how many cuts each axis took. Cells with
/// nearby indices are nearby in space, like a k-d tree's leaves in order.
fn stratum_cell(cell: u32, extents: Vec3) -> ([u32; 3], [u32; 3]) {
    let mut side = extents.to_array();
    let mut coord = [0u32; 3];
    let mut cuts = [0u32; 3];
    for bit in (0..STRATUM_BITS).rev() {
        let axis = if side[0] >= side[1] && side[0] >= side[2] {
            0
        } else if side[1] >= side[2] {
            1
        } else {
            2
        };
        coord[axis] = coord[axis] * 2 + ((cell >> bit) & 1);
        cuts[axis] += 1;
        side[axis] *= 0.5;
    }
    (coord, cuts)
}

/// Stratified emission: the point of the unit cube that particle `i` of the `n` an emitter
/// emits in one step starts from. The cube's 2^21 cells, ordered by [`stratum_cell`] (cuts
/// across the longest side in world units first, so that index order is spatial order),
/// are cut into `n` equal runs; particle `i` takes a uniformly random cell of run `i` and a
/// uniformly random point in it. Each run has measure 1/n, so together the particles are a
/// stratified sample of the uniform distribution (a burst covers its emitter evenly,
/// without clumps or holes), and particles in consecutive slots start close together, which
/// keeps a binning rasteriser's memory traffic local when they are drawn in slot order
/// (BENCHMARKS.md, 2026-12-15). With `n = 1`, or `n ≥ 2^21`, the point is plainly uniform.
/// `extents`: the world size each coordinate of the cube spans ([`Emitter::stratum_extents`]).
/// Four random numbers; shader twin: `stratified_unit_cube` in simulate.wgsl.
pub fn stratified_unit_cube(i: u32, n: u32, extents: Vec3, rng: &mut Rng) -> Vec3 {
    let pick = rng.next_f32();
    let cell = if n > 1 && n < STRATUM_CELLS && i < n {
        let start = curve_start(i, n);
        let run = curve_start(i + 1, n) - start;
        start + ((pick * run as f32) as u32).min(run - 1)
    } else {
        ((pick * STRATUM_CELLS as f32) as u32).min(STRATUM_CELLS - 1)
    };
    let (coord, cuts) = stratum_cell(cell, extents);
    let mut u = [0.0f32; 3];
    for axis in 0..3 {
        u[axis] = (coord[axis] as f32 + rng.next_f32()) / (1u32 << cuts[axis]) as f32;
    }
    Vec3::from(u)
}

/// A new particle from emitter `e`: its position by shape (from the stratified point of
/// `stratum = (i, n)`, see [`stratified_unit_cube`]), its velocity in the cone.
pub fn spawn(e: &Emitter, stratum: (u32, u32), rng: &mut Rng) -> Particle {
    let frame = e.frame();
    let cos_angle = e.angle.to_radians().cos();
    let dir = cone_direction(frame, cos_angle, rng);
    let speed = e.speed[0] + (e.speed[1] - e.speed[0]) * rng.next_f32();
    let lifetime = e.lifetime[0] + (e.lifetime[1] - e.lifetime[0]) * rng.next_f32();
    let u = stratified_unit_cube(stratum.0, stratum.1, e.stratum_extents(), rng);
    let (a, b, c) = (u.x, u.y, u.z);
    let offset = match e.shape {
        EmitterShape::Point => Vec3::ZERO,
        EmitterShape::Sphere => {
            let z = 2.0 * a - 1.0;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = std::f32::consts::TAU * b;
            Vec3::new(r * phi.cos(), r * phi.sin(), z) * (e.radius * c.powf(1.0 / 3.0))
        }
        EmitterShape::Cone => dir * (e.radius * a),
        EmitterShape::Box => (Vec3::new(a, b, c) * 2.0 - Vec3::ONE) * e.half_size,
        EmitterShape::Disc => {
            let r = e.radius * a.sqrt();
            let phi = std::f32::consts::TAU * b;
            frame.0 * (r * phi.cos()) + frame.1 * (r * phi.sin())
        }
    };
    Particle {
        position: (e.position + offset).to_array(),
        age: 0.0,
        velocity: (dir * speed).to_array(),
        lifetime,
    }
}

/// The divergence-free turbulence field at `p` and time `t` (before `strength`).
pub fn curl_field(p: Vec3, t: f32, frequency: f32, speed: f32) -> Vec3 {
    let q = p * frequency;
    let s = t * speed;
    Vec3::new(
        (q.y + 0.9 * s).sin() + 0.5 * (2.1 * q.z + 1.3 * s + 1.0).sin(),
        (q.z + 1.1 * s + 2.0).sin() + 0.5 * (2.1 * q.x + 0.7 * s + 3.0).sin(),
        (q.x + 1.2 * s + 4.0).sin() + 0.5 * (2.1 * q.y + 0.8 * s + 5.0).sin(),
    )
}

/// The attractor's pull at `p`.
pub fn attraction(a: &Attractor, p: Vec3) -> Vec3 {
    let d = a.position - p;
    let r2 = d.dot(d) + ATTRACTOR_SOFTENING * ATTRACTOR_SOFTENING;
    d * (a.strength / (r2 * r2.sqrt()))
}

/// One neighbour's separation push on `pi`, in fixed point (`NEIGHBOUR_SCALE`), or zero when
/// it is at `h` or further (or on top of `pi`).
pub fn separation_fixed(rule: &NeighbourRule, pi: Vec3, pj: Vec3) -> [i32; 3] {
    let d = pi - pj;
    let dist = d.length();
    if dist >= rule.radius || dist < 1e-6 {
        return [0; 3];
    }
    let push = d * (rule.strength * (1.0 - dist / rule.radius) / dist);
    let q = |x: f32| ((x * NEIGHBOUR_SCALE).clamp(-524_288.0, 524_288.0) + 0.5).floor() as i32;
    [q(push.x), q(push.y), q(push.z)]
}

/// The neighbour acceleration of every particle (fixed point), by brute force over all
/// pairs: the reference the GPU's grid must reproduce.
pub fn neighbour_accelerations(rule: &NeighbourRule, particles: &[Particle]) -> Vec<[i32; 3]> {
    particles
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let mut sum = [0i32; 3];
            if !a.alive() {
                return sum;
            }
            let pi = Vec3::from(a.position);
            for (j, b) in particles.iter().enumerate() {
                if i == j || !b.alive() {
                    continue;
                }
                let f = separation_fixed(rule, pi, Vec3::from(b.position));
                for k in 0..3 {
                    sum[k] = sum[k].wrapping_add(f[k]);
                }
            }
            sum
        })
        .collect()
}

/// The acceleration of a live particle before the neighbour term.
pub fn acceleration(forces: &Forces, p: Vec3, v: Vec3, t: f32) -> Vec3 {
    let mut a = forces.gravity + (forces.wind - v) * forces.drag;
    if let Some(at) = &forces.attractor {
        a += attraction(at, p);
    }
    if let Some(tb) = &forces.turbulence {
        a += curl_field(p, t, tb.frequency, tb.speed) * tb.strength;
    }
    a
}

/// Advances one particle in slot `slot` by one step (the update, then a spawn if the slot
/// is free and the emission reaches it).
pub fn step_particle(
    system: &ParticleSystem,
    emission: &Emission,
    step: u64,
    slot: u32,
    mut p: Particle,
    neighbour: [i32; 3],
) -> Particle {
    let dt = system.time_step;
    if p.alive() {
        let (pos, vel) = (Vec3::from(p.position), Vec3::from(p.velocity));
        let t = step as f32 * dt;
        let mut a = acceleration(&system.forces, pos, vel, t);
        if system.neighbours.is_some() {
            let n = Vec3::new(
                neighbour[0] as f32,
                neighbour[1] as f32,
                neighbour[2] as f32,
            );
            a += n * (1.0 / NEIGHBOUR_SCALE);
        }
        let vel = vel + a * dt;
        let pos = pos + vel * dt;
        p.position = pos.to_array();
        p.velocity = vel.to_array();
        p.age += dt;
    }
    let capacity = system.capacity;
    let j = ((slot as u64 + capacity as u64 - emission.cursor as u64) % capacity as u64) as u32;
    if j < emission.total && !p.alive() {
        let count = system.emitters.len().min(MAX_EMITTERS);
        let e = (1..count).fold(0, |e, k| if j >= emission.first[k] { k } else { e });
        let end = emission.first.get(e + 1).copied().unwrap_or(emission.total);
        let stratum = (j - emission.first[e], end - emission.first[e]);
        let mut rng = Rng::new(system.seed, slot, step as u32);
        p = spawn(&system.emitters[e], stratum, &mut rng);
    }
    p
}

/// The CPU reference simulation: the same update as `simulate.wgsl`, slot by slot.
#[derive(Debug, Clone)]
pub struct CpuParticles {
    /// Every slot.
    pub particles: Vec<Particle>,
    /// Steps taken.
    pub step: u64,
}

impl CpuParticles {
    /// All slots empty.
    pub fn new(system: &ParticleSystem) -> Self {
        CpuParticles {
            particles: vec![Particle::default(); system.capacity as usize],
            step: 0,
        }
    }

    /// One time step.
    pub fn step(&mut self, system: &ParticleSystem) {
        let emission = emission_at(system, self.step);
        let neighbours = match &system.neighbours {
            Some(rule) => neighbour_accelerations(rule, &self.particles),
            None => vec![[0; 3]; self.particles.len()],
        };
        for (slot, p) in self.particles.iter_mut().enumerate() {
            *p = step_particle(
                system,
                &emission,
                self.step,
                slot as u32,
                *p,
                neighbours[slot],
            );
        }
        self.step += 1;
    }

    /// Particles alive now.
    pub fn alive(&self) -> usize {
        self.particles.iter().filter(|p| p.alive()).count()
    }
}

/// A uniform value in [0, 1) from a 32-bit key: the top 24 bits of [`pcg`]. CPU twin of
/// particle.wgsl's `hash01`.
pub fn hash01(v: u32) -> f32 {
    (pcg(v) >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The angle (radians) by which the particle in `slot` turns its quad in the view plane:
/// `spin · age` from a start angle hashed from its slot and lifetime.
pub fn quad_angle(slot: u32, p: &Particle, spin: f32) -> f32 {
    spin * p.age + std::f32::consts::TAU * hash01(slot ^ p.lifetime.to_bits())
}

/// The world corners of the view-plane quad of the particle in `slot` seen from `view`, in
/// strip order ((0,0), (1,0), (0,1), (1,1) along right and up): the centre ± half the size
/// over life along the view plane's axes turned by [`quad_angle`]. CPU twin of particle.wgsl's
/// `particle_quad` + `quad_clip` (which `cs_particle_corners` evaluates once a frame).
pub fn quad_corners(
    system: &ParticleSystem,
    slot: u32,
    p: &Particle,
    view: &crate::techniques::billboard::BillboardView,
) -> [Vec3; 4] {
    use crate::techniques::billboard::{BillboardMode, billboard_basis};
    let centre = Vec3::from(p.position);
    let b = billboard_basis(BillboardMode::ViewPlane, centre, view, Vec3::Y);
    let life_t = (p.age / p.lifetime).clamp(0.0, 1.0);
    let size = gradient(&system.size, life_t);
    let (sin, cos) = quad_angle(slot, p, system.spin).sin_cos();
    let right = (b.right * cos + b.up * sin) * size;
    let up = (b.up * cos - b.right * sin) * size;
    [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
        .map(|(x, y): (f32, f32)| centre + right * (x - 0.5) + up * (y - 0.5))
}

/// A gradient's value at `t` (stops sorted by `t`; clamped outside them), evaluated as the
/// shader does, without branches: start at the first stop and, for each segment in turn,
/// `v = mix(v, v_next, clamp((t − t_k) / (t_{k+1} − t_k), 0, 1))`. Segments before `t`'s
/// own end at their far stop, those after it do not move, so this is the piecewise-linear
/// interpolation.
pub fn gradient<T>(stops: &[(f32, T)], t: f32) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let Some(&(_, first)) = stops.first() else {
        panic!("a gradient needs at least one stop (validate() checks it)");
    };
    stops.windows(2).fold(first, |v, w| {
        let ((ta, _), (tb, b)) = (w[0], w[1]);
        let f = ((t - ta) / (tb - ta).max(1e-6)).clamp(0.0, 1.0);
        v * (1.0 - f) + b * f
    })
}

/// Presets: a named set of systems (fire, smoke, fountain, explosion, snow).
pub mod presets;

#[cfg(test)]
mod tests {
    use super::*;

    fn burst_system(count: u32, life: f32) -> ParticleSystem {
        ParticleSystem {
            capacity: count.max(1),
            time_step: 1.0 / 64.0,
            emitters: vec![Emitter {
                lifetime: [life, life],
                bursts: vec![Burst { time: 0.0, count }],
                ..Emitter::default()
            }],
            ..ParticleSystem::default()
        }
    }

    #[test]
    fn a_burst_of_k_emits_k_and_they_die_exactly_at_their_lifetime() {
        let s = burst_system(100, 0.5);
        let mut sim = CpuParticles::new(&s);
        sim.step(&s);
        assert_eq!(sim.alive(), 100);
        // dt = 1/64 is exact: age reaches 0.5 after 32 updates (steps 1..=32).
        for _ in 1..32 {
            sim.step(&s);
        }
        assert_eq!(sim.alive(), 100, "alive at age 31/64 < 0.5");
        sim.step(&s);
        assert_eq!(sim.alive(), 0, "dead at age 32/64 = lifetime");
    }

    #[test]
    fn continuous_emission_follows_the_rate_and_fits_the_capacity() {
        let s = ParticleSystem {
            capacity: 200,
            time_step: 0.01,
            emitters: vec![Emitter {
                rate: 100.0,
                lifetime: [0.5, 1.5],
                ..Emitter::default()
            }],
            ..ParticleSystem::default()
        };
        s.validate().expect("valid");
        let mut sim = CpuParticles::new(&s);
        let mut emitted = 0;
        for step in 0..400 {
            emitted += emission_at(&s, step).total;
            sim.step(&s);
            assert!(sim.alive() <= 200);
        }
        assert_eq!(emitted, 400, "100/s for 4 s");
        // Every emission found a free slot: the live ones are all young enough.
        assert!(
            sim.particles
                .iter()
                .filter(|p| p.alive())
                .all(|p| p.age < 1.5)
        );
    }

    #[test]
    fn too_high_a_rate_for_the_capacity_is_refused_with_the_needed_size() {
        let mut s = ParticleSystem::default();
        s.emitters[0].rate = 5000.0;
        s.emitters[0].lifetime = [1.0, 2.0];
        let e = s.validate().expect_err("over capacity");
        assert!(e.contains("capacity") && e.contains("10167"), "{e}");
        s.capacity = 0;
        assert!(s.validate().expect_err("zero").contains("capacity"));
        let mut s = ParticleSystem::default();
        s.emitters[0].lifetime = [-1.0, 1.0];
        assert!(s.validate().expect_err("negative").contains("lifetime"));
    }

    #[test]
    fn cone_directions_stay_in_the_cone_and_shapes_in_their_regions() {
        let mut rng = Rng::new(3, 4, 5);
        let e = Emitter {
            shape: EmitterShape::Disc,
            direction: Vec3::new(0.0, 0.0, 2.0),
            angle: 30.0,
            radius: 2.0,
            ..Emitter::default()
        };
        for _ in 0..500 {
            let p = spawn(&e, (0, 1), &mut rng);
            let v = Vec3::from(p.velocity);
            assert!(v.normalize().z >= 30f32.to_radians().cos() - 1e-5);
            let pos = Vec3::from(p.position);
            assert!(pos.z.abs() < 1e-5 && pos.length() <= 2.0 + 1e-5);
        }
        let sphere = Emitter {
            shape: EmitterShape::Sphere,
            radius: 1.5,
            ..Emitter::default()
        };
        let boxed = Emitter {
            shape: EmitterShape::Box,
            half_size: Vec3::new(1.0, 2.0, 3.0),
            ..Emitter::default()
        };
        for _ in 0..500 {
            assert!(Vec3::from(spawn(&sphere, (0, 1), &mut rng).position).length() <= 1.5 + 1e-5);
            let b = Vec3::from(spawn(&boxed, (0, 1), &mut rng).position);
            assert!(b.abs().cmple(Vec3::new(1.0, 2.0, 3.0)).all());
        }
    }

    #[test]
    fn strata_runs_are_exact_and_cells_cut_the_longest_side_first() {
        for n in [2u32, 3, 7, 1000, 100_000, 1_000_000, STRATUM_CELLS - 1] {
            for i in [0, 1, n / 3, n - 1, n] {
                let exact = (i as u64 * STRATUM_CELLS as u64 / n as u64) as u32;
                assert_eq!(curve_start(i, n), exact, "i {i} of n {n}");
            }
        }
        // A 4 x 1 x 1 box: the first three cuts halve x (the third on a tie), then y, z, x, …
        let top = |cell: u32| stratum_cell(cell << (STRATUM_BITS - 5), Vec3::new(4.0, 1.0, 1.0));
        assert_eq!(top(0b11000).0, [3 << 7, 0, 0]);
        assert_eq!(top(0b00100).0, [1 << 6, 0, 0]);
        assert_eq!(top(0b00010).0, [0, 1 << 5, 0]);
        assert_eq!(top(0b00001).0, [0, 0, 1 << 5]);
        assert_eq!(top(0).1, [9, 6, 6]);
        // A flat shape is never cut across its missing axis.
        assert_eq!(stratum_cell(12345, Vec3::new(1.0, 1.0, 0.0)).1, [11, 10, 0]);
    }

    #[test]
    fn stratified_emission_covers_the_cube_evenly_and_keeps_neighbours_close() {
        let n = 4096u32;
        let points: Vec<Vec3> = (0..n)
            .map(|i| stratified_unit_cube(i, n, Vec3::ONE, &mut Rng::new(1, i, 2)))
            .collect();
        // Each octant is one eighth of the curve: exactly n/8 particles, the first n/8 in the
        // first octant (a plain random sample is off by about ±22 here).
        let mut octants = [0u32; 8];
        for p in &points {
            assert!(p.cmpge(Vec3::ZERO).all() && p.cmplt(Vec3::ONE).all());
            let o =
                (p.x >= 0.5) as usize | ((p.y >= 0.5) as usize) << 1 | ((p.z >= 0.5) as usize) << 2;
            octants[o] += 1;
        }
        assert_eq!(octants, [n / 8; 8]);
        assert!(
            points[..(n / 8) as usize]
                .iter()
                .all(|p| p.cmplt(Vec3::splat(0.5)).all())
        );
        // Consecutive particles start close together; unstratified ones (n = 1) do not.
        let mean_step = |pts: &[Vec3]| {
            pts.windows(2).map(|w| w[0].distance(w[1])).sum::<f32>() / (pts.len() - 1) as f32
        };
        let plain: Vec<Vec3> = (0..n)
            .map(|i| stratified_unit_cube(0, 1, Vec3::ONE, &mut Rng::new(1, i, 2)))
            .collect();
        assert!(
            mean_step(&points) < 0.25 * mean_step(&plain),
            "{} vs {}",
            mean_step(&points),
            mean_step(&plain)
        );
    }

    #[test]
    fn the_curl_field_is_divergence_free() {
        let h = 1e-3;
        for i in 0..20 {
            let p = Vec3::new(
                i as f32 * 0.37,
                (i * 7 % 5) as f32 * 0.5,
                -(i as f32) * 0.21,
            );
            let div = (curl_field(p + Vec3::X * h, 0.3, 1.3, 1.0).x
                - curl_field(p - Vec3::X * h, 0.3, 1.3, 1.0).x
                + curl_field(p + Vec3::Y * h, 0.3, 1.3, 1.0).y
                - curl_field(p - Vec3::Y * h, 0.3, 1.3, 1.0).y
                + curl_field(p + Vec3::Z * h, 0.3, 1.3, 1.0).z
                - curl_field(p - Vec3::Z * h, 0.3, 1.3, 1.0).z)
                / (2.0 * h);
            assert!(div.abs() < 1e-2, "divergence {div} at {p}");
        }
    }

    #[test]
    fn two_close_particles_are_pushed_apart_symmetrically() {
        let rule = NeighbourRule {
            radius: 1.0,
            strength: 10.0,
        };
        let a = Particle {
            position: [0.0, 0.0, 0.0],
            lifetime: 1.0,
            ..Default::default()
        };
        let b = Particle {
            position: [0.5, 0.0, 0.0],
            ..a
        };
        let far = Particle {
            position: [5.0, 0.0, 0.0],
            ..a
        };
        let acc = neighbour_accelerations(&rule, &[a, b, far]);
        // k (1 - d/h) = 10 · 0.5 = 5, along ∓x.
        assert_eq!(acc[0], [-5 * 4096, 0, 0]);
        assert_eq!(acc[1], [5 * 4096, 0, 0]);
        assert_eq!(acc[2], [0, 0, 0]);
    }

    #[test]
    fn gradients_interpolate_between_stops_and_clamp_outside() {
        let stops = [(0.2, 1.0f32), (0.6, 3.0), (1.0, 0.0)];
        assert_eq!(gradient(&stops, 0.0), 1.0);
        assert!((gradient(&stops, 0.4) - 2.0).abs() < 1e-6);
        assert!((gradient(&stops, 0.8) - 1.5).abs() < 1e-6);
        assert_eq!(gradient(&stops, 1.0), 0.0);
    }

    #[test]
    fn rng_is_deterministic_per_seed_slot_and_step() {
        let draw = |seed, slot, step| {
            let mut r = Rng::new(seed, slot, step);
            (r.next_f32(), r.next_f32())
        };
        assert_eq!(draw(1, 2, 3), draw(1, 2, 3));
        assert_ne!(draw(1, 2, 3), draw(2, 2, 3));
        assert_ne!(draw(1, 2, 3), draw(1, 3, 3));
        let (a, b) = draw(9, 9, 9);
        assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
    }
}
