// Particle simulation, one fixed time step (techniques.md §10). CPU twin: `techniques::particles`
// (`step_particle`, `spawn`, `curl_field`, `attraction`, `separation_fixed`); the tests
// hold them against each other.
// #import particle_common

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
    // xyz: the world size each stratified number spans (`Emitter::stratum_extents`).
    strata: vec4f,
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
// the live particles sorted by bucket (position, slot index as bits), and the fixed-point
// neighbour acceleration.
@group(0) @binding(3) var<storage, read_write> cells: array<u32>;
@group(0) @binding(4) var<storage, read_write> ranks: array<u32>;
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> offsets: array<u32>;
@group(0) @binding(7) var<storage, read_write> sorted: array<vec4f>;
@group(0) @binding(8) var<storage, read_write> accel: array<vec4i>;

const TAU: f32 = 6.28318530718;
const NO_CELL: u32 = 0xffffffffu;

// A number in [0, 1) with 24 random bits; advances `state`.
fn next_random(state: ptr<function, u32>) -> f32 {
    *state = pcg(*state);
    return f32(*state >> 8u) * (1.0 / 16777216.0);
}

// floor(i · 2^21 / n) in 32-bit arithmetic (n < 2^21). CPU twin: `curve_start`.
fn curve_start(i: u32, n: u32) -> u32 {
    let high = i << 11u;
    return ((high / n) << 10u) + (((high % n) << 10u) / n);
}

// Stratified emission: particle i of the n an emitter emits this step takes a random cell of
// the i-th of n equal runs of the unit cube's 2^21 cells, ordered by cutting the longest side
// (in world units, `extents`) in half first, and a random point in it. CPU twin:
// `techniques::particles::stratified_unit_cube` (its doc says why).
fn stratified_unit_cube(i: u32, n: u32, extents: vec3f, rng: ptr<function, u32>) -> vec3f {
    let cells = 1u << 21u;
    let pick = next_random(rng);
    var cell = min(u32(pick * f32(cells)), cells - 1u);
    if n > 1u && n < cells && i < n {
        let start = curve_start(i, n);
        let run = curve_start(i + 1u, n) - start;
        cell = start + min(u32(pick * f32(run)), run - 1u);
    }
    var side = extents;
    var coord = vec3u(0u);
    var cuts = vec3u(0u);
    for (var bit = 21u; bit > 0u; bit--) {
        let b = (cell >> (bit - 1u)) & 1u;
        if side.x >= side.y && side.x >= side.z {
            coord.x = coord.x * 2u + b;
            cuts.x += 1u;
            side.x *= 0.5;
        } else if side.y >= side.z {
            coord.y = coord.y * 2u + b;
            cuts.y += 1u;
            side.y *= 0.5;
        } else {
            coord.z = coord.z * 2u + b;
            cuts.z += 1u;
            side.z *= 0.5;
        }
    }
    let jitter = vec3f(next_random(rng), next_random(rng), next_random(rng));
    return (vec3f(coord) + jitter) / vec3f(vec3u(1u) << cuts);
}

fn spawn(e: EmitterParams, shape: u32, stratum: vec2u, rng: ptr<function, u32>) -> Particle {
    let cos_t = 1.0 - next_random(rng) * (1.0 - e.e1.w);
    let sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
    let phi = TAU * next_random(rng);
    let dir = e.e1.xyz * (sin_t * cos(phi)) + e.e2.xyz * (sin_t * sin(phi)) + e.axis.xyz * cos_t;
    let speed = e.ranges.x + (e.ranges.y - e.ranges.x) * next_random(rng);
    let lifetime = e.ranges.z + (e.ranges.w - e.ranges.z) * next_random(rng);
    let u = stratified_unit_cube(stratum.x, stratum.y, e.strata.xyz, rng);
    let a = u.x;
    let b = u.y;
    let c = u.z;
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

// Rows of cells along x hash by (y, z) and then run on in consecutive buckets, so the three
// cells x − 1, x, x + 1 of a row are one contiguous range of the sorted order.
fn bucket(c: vec3i) -> u32 {
    let row = pcg(u32(c.y) ^ pcg(u32(c.z)));
    return (row + u32(c.x)) & (sim.counts.w - 1u);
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

// Exclusive prefix sum of the bucket counts in three dispatches with no barriers: (1) each
// thread sums one chunk of SCAN_CHUNK buckets, (2) one thread scans the chunk totals, (3)
// each thread rescans its chunk from its start. The chunk totals live after the table in
// `offsets` (the table size is a multiple of SCAN_CHUNK).
const SCAN_CHUNK: u32 = 64u;

@compute @workgroup_size(64)
fn cs_scan_chunks(@builtin(global_invocation_id) id: vec3u) {
    let chunks = sim.counts.w / SCAN_CHUNK;
    if id.x >= chunks {
        return;
    }
    var sum = 0u;
    for (var k = id.x * SCAN_CHUNK; k < (id.x + 1u) * SCAN_CHUNK; k++) {
        sum += atomicLoad(&counts[k]);
    }
    offsets[sim.counts.w + id.x] = sum;
}

@compute @workgroup_size(1)
fn cs_scan_totals() {
    let chunks = sim.counts.w / SCAN_CHUNK;
    var run = 0u;
    for (var k = 0u; k < chunks; k++) {
        let total = offsets[sim.counts.w + k];
        offsets[sim.counts.w + k] = run;
        run += total;
    }
}

@compute @workgroup_size(64)
fn cs_scan_finish(@builtin(global_invocation_id) id: vec3u) {
    let chunks = sim.counts.w / SCAN_CHUNK;
    if id.x >= chunks {
        return;
    }
    var run = offsets[sim.counts.w + id.x];
    for (var k = id.x * SCAN_CHUNK; k < (id.x + 1u) * SCAN_CHUNK; k++) {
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
    sorted[offsets[cells[i]] + ranks[i]] = vec4f(particles[i].pos_age.xyz, bitcast<f32>(i));
}

// The separation push on each live particle from every particle closer than h: the
// particles of the 27 cells around, visited as 9 rows of 3 cells (one or, where the table wraps, two ranges of the
// sorted order each). A bucket may also hold far cells (hash collisions), so a candidate
// counts only when its own cell is one of the 27.
// Threads take the live particles in grid order, so neighbouring threads read the same
// rows (cache reuse); dead slots get no acceleration (the update skips them).
@compute @workgroup_size(64)
fn cs_neighbours(@builtin(global_invocation_id) id: vec3u) {
    let last = sim.counts.w - 1u;
    let alive_total = offsets[last] + atomicLoad(&counts[last]);
    if id.x >= alive_total {
        return;
    }
    let me = sorted[id.x];
    let i = bitcast<u32>(me.w);
    var sum = vec3i(0);
    {
        let pi = me.xyz;
        let c = cell_of(pi);
        for (var dz = -1; dz <= 1; dz++) {
            for (var dy = -1; dy <= 1; dy++) {
                let lo = bucket(vec3i(c.x - 1, c.y + dy, c.z + dz));
                let hi = bucket(vec3i(c.x + 1, c.y + dy, c.z + dz));
                let start = offsets[lo];
                let end = offsets[hi] + atomicLoad(&counts[hi]);
                let wraps = hi < lo;
                // [start, end) or, wrapped, [start, alive_total) then [0, end).
                var s = start;
                var stop = select(end, alive_total, wraps);
                var second = wraps;
                loop {
                    if s >= stop {
                        if !second {
                            break;
                        }
                        second = false;
                        s = 0u;
                        stop = end;
                        continue;
                    }
                    let entry = sorted[s];
                    s++;
                    let j = bitcast<u32>(entry.w);
                    let pj = entry.xyz;
                    let cj = cell_of(pj);
                    if j != i && cj.y == c.y + dy && cj.z == c.z + dz && abs(cj.x - c.x) <= 1 {
                        sum += separation_fixed(pi, pj);
                    }
                }
            }
        }
    }
    accel[i] = vec4i(sum, 0);
}

// Which forces a system has: pipeline constants, so the update of a system without them
// does not carry their code (lavapipe runs both sides of a branch under a mask).
override HAS_ATTRACTOR: bool = false;
override HAS_TURBULENCE: bool = false;
override HAS_NEIGHBOURS: bool = false;

// Semi-implicit Euler for every live particle; dead ones are left as they are.
@compute @workgroup_size(64)
fn cs_update(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= sim.counts.x {
        return;
    }
    let p = particles[i];
    if !particle_alive(p) {
        return;
    }
    let dt = sim.wind.w;
    var pos = p.pos_age.xyz;
    var vel = p.vel_life.xyz;
    let t = f32(step_params.step) * dt;
    var a = sim.gravity.xyz + (sim.wind.xyz - vel) * sim.gravity.w;
    if HAS_ATTRACTOR {
        a += attraction(pos);
    }
    if HAS_TURBULENCE {
        a += curl_field(pos, t, sim.turbulence.y, sim.turbulence.z) * sim.turbulence.x;
    }
    if HAS_NEIGHBOURS {
        a += vec3f(accel[i].xyz) * (1.0 / sim.neighbours.w);
    }
    vel = vel + a * dt;
    pos = pos + vel * dt;
    particles[i] = Particle(vec4f(pos, p.pos_age.w + dt), vec4f(vel, p.vel_life.w));
}

// Emission, after the update: new particle k of the step goes to slot cursor + k (mod
// capacity) if that slot's particle is dead; one thread per new particle.
@compute @workgroup_size(64)
fn cs_spawn(@builtin(global_invocation_id) id: vec3u) {
    let k = id.x;
    let capacity = sim.counts.x;
    if k >= step_params.total {
        return;
    }
    var slot = step_params.cursor + k;
    if slot >= capacity {
        slot -= capacity;
    }
    if particle_alive(particles[slot]) {
        return;
    }
    var e = 0u;
    for (var m = 1u; m < sim.counts.y; m++) {
        if k >= step_params.first[m] {
            e = m;
        }
    }
    // Emitter e's particles of this step are k in first[e]..first[e + 1] (the last one's
    // run ends at the total; `first` holds MAX_EMITTERS = 4 entries).
    var end = step_params.total;
    if e + 1u < 4u {
        end = step_params.first[e + 1u];
    }
    let stratum = vec2u(k - step_params.first[e], end - step_params.first[e]);
    var rng = pcg(sim.counts.z ^ pcg(slot ^ pcg(step_params.step)));
    particles[slot] = spawn(sim.emitters[e], sim.shapes[e], stratum, &rng);
}
