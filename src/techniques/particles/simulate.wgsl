// Particle simulation, one fixed time step (SPEC §10). CPU twin: `techniques::particles`
// (`step_particle`, `spawn`, `curl_field`, `attraction`, `separation_fixed`); the tests
// hold them against each other. Prepended: particle_common.wgsl.

struct EmitterParams {
    // xyz: centre (apex of a cone); w: radius.
    position: vec4f,
    // The frame of the emission direction: e1, e2 and the axis; e1.w = cos(half-angle).
    e1: vec4f,
    e2: vec4f,
    axis: vec4f,
    // xyz: half extents of a box.
    half_size: vec4f,
    // speed min, speed max, lifetime min, lifetime max.
    ranges: vec4f,
};

struct SimParams {
    // xyz: gravity; w: drag.
    gravity: vec4f,
    // xyz: wind; w: time step dt.
    wind: vec4f,
    // xyz: attractor position; w: its strength (0 = none).
    attractor: vec4f,
    // strength (0 = none), frequency, speed, attractor softening.
    turbulence: vec4f,
    // radius h, strength k, 1 = rule on, fixed-point scale.
    neighbours: vec4f,
    // capacity, emitter count, seed, hash table size (a power of two).
    counts: vec4u,
    // Shape code of each emitter (point 0, sphere 1, cone 2, box 3, disc 4).
    shapes: vec4u,
    emitters: array<EmitterParams, 4>,
};

// What this step emits (`techniques::particles::Emission`).
struct StepParams {
    step: u32,
    cursor: u32,
    total: u32,
    _pad: u32,
    first: vec4u,
};

@group(0) @binding(0) var<storage, read_write> particles: array<Particle>;
@group(0) @binding(1) var<uniform> sim: SimParams;
@group(0) @binding(2) var<uniform> step_params: StepParams;
// Neighbour grid: bucket and rank of each particle, particles per bucket, bucket starts,
// particle indices sorted by bucket, and the fixed-point neighbour acceleration.
@group(0) @binding(3) var<storage, read_write> cells: array<u32>;
@group(0) @binding(4) var<storage, read_write> ranks: array<u32>;
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> offsets: array<u32>;
@group(0) @binding(7) var<storage, read_write> sorted: array<u32>;
@group(0) @binding(8) var<storage, read_write> accel: array<vec4i>;

const TAU: f32 = 6.28318530718;
const NO_CELL: u32 = 0xffffffffu;

// PCG hash (Jarzynski & Olano 2020).
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// A number in [0, 1) with 24 random bits; advances `state`.
fn next_random(state: ptr<function, u32>) -> f32 {
    *state = pcg(*state);
    return f32(*state >> 8u) * (1.0 / 16777216.0);
}

fn spawn(e: EmitterParams, shape: u32, rng: ptr<function, u32>) -> Particle {
    let cos_t = 1.0 - next_random(rng) * (1.0 - e.e1.w);
    let sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
    let phi = TAU * next_random(rng);
    let dir = e.e1.xyz * (sin_t * cos(phi)) + e.e2.xyz * (sin_t * sin(phi)) + e.axis.xyz * cos_t;
    let speed = e.ranges.x + (e.ranges.y - e.ranges.x) * next_random(rng);
    let lifetime = e.ranges.z + (e.ranges.w - e.ranges.z) * next_random(rng);
    let a = next_random(rng);
    let b = next_random(rng);
    let c = next_random(rng);
    var offset = vec3f(0.0);
    switch shape {
        case 1u: {
            let z = 2.0 * a - 1.0;
            let r = sqrt(max(1.0 - z * z, 0.0));
            let p = TAU * b;
            offset = vec3f(r * cos(p), r * sin(p), z) * (e.position.w * pow(c, 1.0 / 3.0));
        }
        case 2u: {
            offset = dir * (e.position.w * a);
        }
        case 3u: {
            offset = (vec3f(a, b, c) * 2.0 - vec3f(1.0)) * e.half_size.xyz;
        }
        case 4u: {
            let r = e.position.w * sqrt(a);
            let p = TAU * b;
            offset = e.e1.xyz * (r * cos(p)) + e.e2.xyz * (r * sin(p));
        }
        default: {}
    }
    return Particle(vec4f(e.position.xyz + offset, 0.0), vec4f(dir * speed, lifetime));
}

fn curl_field(p: vec3f, t: f32, frequency: f32, speed: f32) -> vec3f {
    let q = p * frequency;
    let s = t * speed;
    return vec3f(
        sin(q.y + 0.9 * s) + 0.5 * sin(2.1 * q.z + 1.3 * s + 1.0),
        sin(q.z + 1.1 * s + 2.0) + 0.5 * sin(2.1 * q.x + 0.7 * s + 3.0),
        sin(q.x + 1.2 * s + 4.0) + 0.5 * sin(2.1 * q.y + 0.8 * s + 5.0),
    );
}

fn attraction(p: vec3f) -> vec3f {
    let d = sim.attractor.xyz - p;
    let eps = sim.turbulence.w;
    let r2 = dot(d, d) + eps * eps;
    return d * (sim.attractor.w / (r2 * sqrt(r2)));
}

// The grid bucket of a point: cell = floor(p / h), hashed into the table.
fn cell_of(p: vec3f) -> vec3i {
    return vec3i(floor(p / sim.neighbours.x));
}

fn bucket(c: vec3i) -> u32 {
    let h = (u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u) ^ (u32(c.z) * 83492791u);
    return h & (sim.counts.w - 1u);
}

// k (1 − d/h) (pi − pj)/d for d < h, in fixed point.
fn separation_fixed(pi: vec3f, pj: vec3f) -> vec3i {
    let d = pi - pj;
    let dist = length(d);
    if dist >= sim.neighbours.x || dist < 1e-6 {
        return vec3i(0);
    }
    let push = d * (sim.neighbours.y * (1.0 - dist / sim.neighbours.x) / dist);
    let scaled = clamp(push * sim.neighbours.w, vec3f(-524288.0), vec3f(524288.0));
    return vec3i(floor(scaled + 0.5));
}

@compute @workgroup_size(64)
fn cs_clear_grid(@builtin(global_invocation_id) id: vec3u) {
    if id.x < sim.counts.w {
        atomicStore(&counts[id.x], 0u);
    }
}

@compute @workgroup_size(64)
fn cs_count(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= sim.counts.x {
        return;
    }
    let p = particles[i];
    if particle_alive(p) {
        let b = bucket(cell_of(p.pos_age.xyz));
        cells[i] = b;
        ranks[i] = atomicAdd(&counts[b], 1u);
    } else {
        cells[i] = NO_CELL;
    }
}

var<workgroup> partial_sums: array<u32, 256>;

// Exclusive prefix sum of the bucket counts, by one workgroup: each thread sums a chunk,
// the 256 chunk sums are scanned in shared memory, then each chunk is written out.
@compute @workgroup_size(256)
fn cs_scan(@builtin(local_invocation_index) t: u32) {
    let m = sim.counts.w;
    let chunk = (m + 255u) / 256u;
    let start = min(t * chunk, m);
    let end = min(start + chunk, m);
    var sum = 0u;
    for (var k = start; k < end; k++) {
        sum += atomicLoad(&counts[k]);
    }
    partial_sums[t] = sum;
    workgroupBarrier();
    for (var off = 1u; off < 256u; off <<= 1u) {
        var v = 0u;
        if t >= off {
            v = partial_sums[t - off];
        }
        workgroupBarrier();
        partial_sums[t] += v;
        workgroupBarrier();
    }
    var run = partial_sums[t] - sum;
    for (var k = start; k < end; k++) {
        offsets[k] = run;
        run += atomicLoad(&counts[k]);
    }
}

@compute @workgroup_size(64)
fn cs_scatter(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= sim.counts.x || cells[i] == NO_CELL {
        return;
    }
    sorted[offsets[cells[i]] + ranks[i]] = i;
}

// The separation push from every particle closer than h: the 27 cells around, each hashed
// bucket visited once (two cells may share one), the distance test rejecting the rest.
@compute @workgroup_size(64)
fn cs_neighbours(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= sim.counts.x {
        return;
    }
    var sum = vec3i(0);
    let p = particles[i];
    if particle_alive(p) {
        let pi = p.pos_age.xyz;
        let c = cell_of(pi);
        var seen: array<u32, 27>;
        var n_seen = 0u;
        for (var dz = -1; dz <= 1; dz++) {
            for (var dy = -1; dy <= 1; dy++) {
                for (var dx = -1; dx <= 1; dx++) {
                    let b = bucket(c + vec3i(dx, dy, dz));
                    var duplicate = false;
                    for (var k = 0u; k < n_seen; k++) {
                        if seen[k] == b {
                            duplicate = true;
                        }
                    }
                    if duplicate {
                        continue;
                    }
                    seen[n_seen] = b;
                    n_seen++;
                    let start = offsets[b];
                    let end = start + atomicLoad(&counts[b]);
                    for (var s = start; s < end; s++) {
                        let j = sorted[s];
                        if j != i {
                            sum += separation_fixed(pi, particles[j].pos_age.xyz);
                        }
                    }
                }
            }
        }
    }
    accel[i] = vec4i(sum, 0);
}

@compute @workgroup_size(64)
fn cs_update(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    let capacity = sim.counts.x;
    if i >= capacity {
        return;
    }
    var p = particles[i];
    let dt = sim.wind.w;
    if particle_alive(p) {
        var pos = p.pos_age.xyz;
        var vel = p.vel_life.xyz;
        let t = f32(step_params.step) * dt;
        var a = sim.gravity.xyz + (sim.wind.xyz - vel) * sim.gravity.w;
        if sim.attractor.w != 0.0 {
            a += attraction(pos);
        }
        if sim.turbulence.x != 0.0 {
            a += curl_field(pos, t, sim.turbulence.y, sim.turbulence.z) * sim.turbulence.x;
        }
        if sim.neighbours.z > 0.5 {
            a += vec3f(accel[i].xyz) * (1.0 / sim.neighbours.w);
        }
        vel = vel + a * dt;
        pos = pos + vel * dt;
        p = Particle(vec4f(pos, p.pos_age.w + dt), vec4f(vel, p.vel_life.w));
    }
    // Emission: the step's new particles take the free slots after the cursor.
    let j = (i + capacity - step_params.cursor) % capacity;
    if j < step_params.total && !particle_alive(p) {
        var e = 0u;
        for (var k = 1u; k < sim.counts.y; k++) {
            if j >= step_params.first[k] {
                e = k;
            }
        }
        var rng = pcg(sim.counts.z ^ pcg(i ^ pcg(step_params.step)));
        p = spawn(sim.emitters[e], sim.shapes[e], &rng);
    }
    particles[i] = p;
}
