// Particles drawn as view-plane-aligned billboards (techniques.md §7 mode 1, techniques.md §10), one quad
// per slot in an indexed quad list (`gpu::QuadIndices`; dead slots are clipped away).
// Colour and size are gradients over life (CPU twin: `techniques::particles::gradient`);
// alpha-blended systems read the slots in the back-to-front order of sort.wgsl. The main
// view draws quads cs_particle_corners computed once a frame (vs_particle_corners); other
// views compute them in the vertex stage (vs_particle), with the same functions.
// #import frame
// #import billboard_basis
// #import particle_common

struct ParticleLook {
    // t of the four colour stops (unused stops repeat the last one).
    color_t: vec4f,
    colors: array<vec4f, 4>,
    // t and size of the four size stops.
    size_t: vec4f,
    sizes: vec4f,
    // x: spin (radians per second); y: unused; z: soft-particle fade distance (0 = off);
    // w: unused.
    misc: vec4f,
    // x: the grid cell size the "particle cells" debug view colours by.
    debug: vec4f,
};

// Pipeline constants (lavapipe runs both sides of a branch under a mask, so choices that are
// the same for a whole draw are made when the pipeline is built): read the slots through the
// back-to-front order (alpha systems), draw the soft disc rather than sample the texture,
// colour by grid cell (the debug view).
override SORTED: bool = false;
override SPRITE_DISC: bool = false;
override DEBUG_CELLS: bool = false;

@group(1) @binding(0) var<storage, read> draw_particles: array<Particle>;
@group(1) @binding(1) var<storage, read> draw_order: array<u32>;
@group(1) @binding(2) var<uniform> look: ParticleLook;
@group(1) @binding(3) var particle_texture: texture_2d<f32>;
@group(1) @binding(4) var particle_sampler: sampler;

// Gradient through four stops (t sorted), branch-free: each segment in turn moves the value
// towards its far stop by clamp((t − t_k) / (t_{k+1} − t_k), 0, 1). CPU twin:
// `techniques::particles::gradient`.
fn segment(t: f32, ta: f32, tb: f32) -> f32 {
    return clamp((t - ta) / max(tb - ta, 1e-6), 0.0, 1.0);
}

fn gradient_color(t: f32) -> vec4f {
    var c = look.colors[0];
    c = c * (1.0 - segment(t, look.color_t.x, look.color_t.y)) + look.colors[1] * segment(t, look.color_t.x, look.color_t.y);
    c = c * (1.0 - segment(t, look.color_t.y, look.color_t.z)) + look.colors[2] * segment(t, look.color_t.y, look.color_t.z);
    c = c * (1.0 - segment(t, look.color_t.z, look.color_t.w)) + look.colors[3] * segment(t, look.color_t.z, look.color_t.w);
    return c;
}

fn gradient_size(t: f32) -> f32 {
    var s = look.sizes.x;
    s = s * (1.0 - segment(t, look.size_t.x, look.size_t.y)) + look.sizes.y * segment(t, look.size_t.x, look.size_t.y);
    s = s * (1.0 - segment(t, look.size_t.y, look.size_t.z)) + look.sizes.z * segment(t, look.size_t.y, look.size_t.z);
    s = s * (1.0 - segment(t, look.size_t.z, look.size_t.w)) + look.sizes.w * segment(t, look.size_t.z, look.size_t.w);
    return s;
}

// A uniform value in [0, 1): the top 24 bits of pcg. CPU twin: `techniques::particles::hash01`.
fn hash01(v: u32) -> f32 {
    return f32(pcg(v) >> 8u) * (1.0 / 16777216.0);
}

struct ParticleOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
    @location(1) color: vec4f,
    // Distance in front of the eye along the view direction.
    @location(2) view_depth: f32,
};

// One particle's quad for the frame's camera: its centre and its two half-extents (right
// and up, turned by the particle's angle and scaled by its size), and its colour.
struct ParticleQuad {
    alive: bool,
    centre: vec3f,
    right: vec3f,
    up: vec3f,
    color: vec4f,
};

fn particle_quad(slot: u32) -> ParticleQuad {
    let p = draw_particles[slot];
    var q: ParticleQuad;
    q.alive = particle_alive(p);
    let age = p.pos_age.w;
    let life_t = clamp(age / p.vel_life.w, 0.0, 1.0);
    q.centre = p.pos_age.xyz;
    let cam = camera_axes();
    let b = billboard_basis(1u, q.centre, frame.camera_pos.xyz, cam.forward, cam.up, vec3f(0.0, 1.0, 0.0));
    // Each particle turns in the view plane from its own start angle.
    let angle = look.misc.x * age + 6.2831853 * hash01(slot ^ bitcast<u32>(p.vel_life.w));
    let size = gradient_size(life_t);
    q.right = (b.right * cos(angle) + b.up * sin(angle)) * size;
    q.up = (b.up * cos(angle) - b.right * sin(angle)) * size;
    q.color = gradient_color(life_t);
    return q;
}

// The clip position of corner `corner` (0..4, `strip_corner`) of a quad; a dead slot's
// corners lie behind the near plane, so its whole quad is clipped.
fn quad_clip(q: ParticleQuad, corner: u32) -> vec4f {
    if !q.alive {
        return vec4f(0.0, 0.0, -2.0, 1.0);
    }
    let c = strip_corner(corner) - vec2f(0.5);
    return frame.view_proj * vec4f(q.centre + q.right * c.x + q.up * c.y, 1.0);
}

// Distance in front of the eye of a clip position: w for a perspective projection, from z
// for an orthographic one (z = p22 z_view + p32, the terms `linear_depth` uses).
fn clip_view_depth(clip: vec4f) -> f32 {
    if frame.light_count.y == 1u {
        return (frame.viewport.w - clip.z) / frame.viewport.z;
    }
    return clip.w;
}

fn particle_out(clip: vec4f, corner: u32, color: vec4f) -> ParticleOut {
    let c = strip_corner(corner);
    return ParticleOut(clip, vec2f(c.x, 1.0 - c.y), color, clip_view_depth(clip));
}

// The slot a quad of the list draws: in order, or back to front (alpha systems).
fn drawn_slot(quad: u32) -> u32 {
    if SORTED {
        return draw_order[quad];
    }
    return quad;
}

@vertex
fn vs_particle(@builtin(vertex_index) vertex: u32) -> ParticleOut {
    let v = quad_vertex(vertex);
    let slot = drawn_slot(v.quad);
    let q = particle_quad(slot);
    var color = q.color;
    if DEBUG_CELLS {
        // Debug view: one colour per grid cell (the neighbour rule's cells).
        let cell = vec3i(floor(q.centre / look.debug.x));
        let h = (bitcast<u32>(cell.x) * 73856093u) ^ (bitcast<u32>(cell.y) * 19349663u) ^ (bitcast<u32>(cell.z) * 83492791u);
        color = vec4f(hash01(h), hash01(h ^ 0x5bd1e995u), hash01(h ^ 0x27d4eb2du), 1.0);
    }
    return particle_out(quad_clip(q, v.corner), v.corner, color);
}

// The main view's quads, computed once a frame by cs_particle_corners (4 clip positions and
// one colour a slot): lavapipe runs the vertex stage on one thread and each slot's four
// corners would repeat the particle's arithmetic there; a compute pass spreads it over
// every core, once a particle.
@group(1) @binding(5) var<storage, read> corner_clips: array<vec4f>;
@group(1) @binding(6) var<storage, read> quad_colors: array<vec4f>;

@vertex
fn vs_particle_corners(@builtin(vertex_index) vertex: u32) -> ParticleOut {
    let v = quad_vertex(vertex);
    let slot = drawn_slot(v.quad);
    return particle_out(corner_clips[4u * slot + v.corner], v.corner, quad_colors[slot]);
}

@group(1) @binding(7) var<storage, read_write> out_corner_clips: array<vec4f>;
@group(1) @binding(8) var<storage, read_write> out_quad_colors: array<vec4f>;

@compute @workgroup_size(64)
fn cs_particle_corners(@builtin(global_invocation_id) id: vec3u) {
    let slot = id.x;
    if slot >= arrayLength(&draw_particles) {
        return;
    }
    let q = particle_quad(slot);
    for (var k = 0u; k < 4u; k++) {
        out_corner_clips[4u * slot + k] = quad_clip(q, k);
    }
    out_quad_colors[slot] = q.color;
}

// The sprite: the texture, or the soft disc (1 − r²)² the `soft_disc` texture holds.
fn sprite(uv: vec2f) -> vec4f {
    if SPRITE_DISC {
        let d = uv * 2.0 - vec2f(1.0);
        let a = max(1.0 - dot(d, d), 0.0);
        return vec4f(1.0, 1.0, 1.0, a * a);
    }
    return textureSample(particle_texture, particle_sampler, uv);
}

@fragment
fn fs_particle(in: ParticleOut) -> @location(0) vec4f {
    return sprite(in.uv) * in.color;
}

// Soft particles: the scene depth behind the fragment, linearised with the projection
// terms of the frame uniform, fades the particle out where it nears the surface.
@group(2) @binding(0) var scene_depth: texture_depth_2d;
@group(3) @binding(0) var scene_depth_ms: texture_depth_multisampled_2d;

fn linear_depth(z: f32) -> f32 {
    let p22 = frame.viewport.z;
    let p32 = frame.viewport.w;
    if frame.light_count.y == 1u {
        return (p32 - z) / p22;
    }
    return p32 / (z + p22);
}

fn soft_fade(in: ParticleOut, z: f32) -> f32 {
    return clamp((linear_depth(z) - in.view_depth) / look.misc.z, 0.0, 1.0);
}

@fragment
fn fs_particle_soft(in: ParticleOut) -> @location(0) vec4f {
    let z = textureLoad(scene_depth, vec2i(in.clip.xy), 0);
    let c = sprite(in.uv) * in.color;
    return vec4f(c.rgb, c.a * soft_fade(in, z));
}

@fragment
fn fs_particle_soft_ms(in: ParticleOut) -> @location(0) vec4f {
    let z = textureLoad(scene_depth_ms, vec2i(in.clip.xy), 0);
    let c = sprite(in.uv) * in.color;
    return vec4f(c.rgb, c.a * soft_fade(in, z));
}
