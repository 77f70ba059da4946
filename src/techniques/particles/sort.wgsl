// Back-to-front order of an alpha-blended particle system, a bitonic sort on the GPU
// (techniques.md §10). Keys: the view depth of live particles, descending (dead ones last).
// #import particle_common

struct SortView {
    // xyz: eye; w: unused.
    eye: vec4f,
    // xyz: unit view direction.
    forward: vec4f,
    // capacity, padded length (a power of two), 0, 0.
    counts: vec4u,
};

struct SortStep {
    // Bitonic block size k and compare distance j.
    k: u32,
    j: u32,
    _pad0: u32,
    _pad1: u32,
};

@group(0) @binding(0) var<storage, read> sort_particles: array<Particle>;
@group(0) @binding(1) var<storage, read_write> keys: array<u32>;
@group(0) @binding(2) var<storage, read_write> order: array<u32>;
@group(0) @binding(3) var<uniform> sort_view: SortView;
@group(0) @binding(4) var<uniform> sort_step: SortStep;

// Larger depth → smaller key, so an ascending sort is back to front.
@compute @workgroup_size(64)
fn cs_sort_keys(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= sort_view.counts.y {
        return;
    }
    var key = 0xffffffffu;
    if i < sort_view.counts.x {
        let p = sort_particles[i];
        if particle_alive(p) {
            let depth = max(dot(p.pos_age.xyz - sort_view.eye.xyz, sort_view.forward.xyz), 0.0);
            key = 0xfffffffeu - bitcast<u32>(depth);
        }
    }
    keys[i] = key;
    order[i] = i;
}

// One compare-exchange stage of the bitonic network: element i against i + j, ascending
// where bit k of i is clear; ties broken by index so the order is total.
@compute @workgroup_size(64)
fn cs_sort_step(@builtin(global_invocation_id) id: vec3u) {
    let t = id.x;
    let j = sort_step.j;
    if t >= sort_view.counts.y / 2u {
        return;
    }
    let i = (t / j) * 2u * j + (t % j);
    let l = i + j;
    let ascending = (i & sort_step.k) == 0u;
    let ki = keys[i];
    let kl = keys[l];
    let oi = order[i];
    let ol = order[l];
    let greater = ki > kl || (ki == kl && oi > ol);
    if greater == ascending {
        keys[i] = kl;
        keys[l] = ki;
        order[i] = ol;
        order[l] = oi;
    }
}
