// Billboards (techniques.md §7) and sprites. CPU twin: `techniques::billboard::billboard_basis`.
// #import frame
// #import billboard_basis
// #import octahedral
// #import shadows

// The orientation mode, a pipeline constant (`BillboardMode::shader_mode`) so the compiler
// keeps one branch of `billboard_basis`.
override BILLBOARD_MODE: u32 = 0u;

struct BillboardParams {
    // xyz: axis (world up for the world-oriented modes); w: unused.
    axis_mode: vec4f,
    // xy: size; z: alpha-test cutoff (0 = none); w: quads per instance (crossed axial).
    size: vec4f,
    // xy: anchor offset of the quad centre, in units of size (0,0 = centred; 0,0.5 = bottom);
    // z: the group's tag in the pixel probe's records.
    anchor: vec4f,
    tint: vec4f,
};

@group(1) @binding(0) var<storage, read> centres: array<vec4f>;
@group(1) @binding(1) var<uniform> params: BillboardParams;
@group(1) @binding(2) var billboard_texture: texture_2d<f32>;
@group(1) @binding(3) var billboard_sampler: sampler;
// The part of the card each view's image covers, [x0, y0, x1, y1] as fractions of the card
// (y up): one entry, or one per atlas cell. Impostor cards are trimmed to their object's
// silhouette so the rest of the square is not rasterised (`impostor::silhouette_rect`);
// other groups use the whole card, (0, 0, 1, 1).
@group(1) @binding(5) var<storage, read> card_rects: array<vec4f>;

struct BillboardOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
};

// Groups of single quads are drawn as one indexed quad list (QUAD_LIST, a pipeline constant;
// `gpu::QuadIndices`), crossed axial groups as instances of 6 vertices a quad.
override QUAD_LIST: bool = false;

// Impostor atlases (pipeline constants): cells per side (0 = one captured view) and whether
// they cover the upper hemisphere or the whole sphere of directions. Each instance shows the
// cell nearest to its own direction to the eye, on a quad facing that cell's direction with
// the capture camera's basis (`impostor::capture_camera`: up = world y, or z looking along y).
override ATLAS_CELLS: u32 = 0u;
override ATLAS_HEMISPHERE: bool = true;

// One corner of an instance: its clip position, uv, the basis of its quad and (atlases)
// the cell it shows.
struct BillboardCorner {
    clip: vec4f,
    uv: vec2f,
    basis: Basis,
    cell: vec2u,
    world: vec3f,
    // The instance, its quad (crossed axial: 0..quads) and the atlas view it shows.
    ids: vec3u,
};

fn billboard_corner(v: u32, i: u32) -> BillboardCorner {
    let centre = centres[i].xyz;
    let cam = camera_axes();
    var b = billboard_basis(BILLBOARD_MODE, centre, frame.camera_pos.xyz, cam.forward, cam.up, params.axis_mode.xyz);
    var c = strip_corner(v);
    var quad = 0u;
    if !QUAD_LIST {
        // Crossed axial: quads 0 and 1 cross at 90° about the axis; a third one lies across
        // the axis (it is what remains visible when the group is seen along its axis).
        let quads = max(u32(params.size.w + 0.5), 1u);
        let k = v / 6u;
        quad = k;
        if quads > 1u && k == 1u {
            b = Basis(b.normal, b.up, -b.right);
        } else if quads > 1u && k == 2u {
            b = Basis(b.right, b.normal, -b.up);
        }
        c = quad_corner(v);
    }
    var cell = vec2u(0u);
    var view = 0u;
    if ATLAS_CELLS > 0u {
        var to_eye = frame.camera_pos.xyz - centre;
        if dot(to_eye, to_eye) < 1e-12 {
            to_eye = -cam.forward;
        }
        let cells = f32(ATLAS_CELLS);
        cell = octahedral_cell(normalize(to_eye), ATLAS_CELLS, ATLAS_HEMISPHERE);
        let captured = octahedral_decode((vec2f(cell) + vec2f(0.5)) / cells, ATLAS_HEMISPHERE);
        b = keep_normal(captured, vec3f(0.0, 1.0, 0.0), vec3f(0.0, 0.0, 1.0));
        view = cell.y * ATLAS_CELLS + cell.x;
    }
    let rect = card_rects[view];
    c = mix(rect.xy, rect.zw, c);
    var uv = vec2f(c.x, 1.0 - c.y);
    if ATLAS_CELLS > 0u {
        uv = (vec2f(cell) + uv) / f32(ATLAS_CELLS);
    }
    let local = (c - vec2f(0.5)) * params.size.xy;
    let lift = params.anchor.xy * params.size.xy;
    let world = centre + b.right * local.x + b.up * local.y + params.axis_mode.xyz * lift.y + b.right * lift.x;
    return BillboardCorner(frame.view_proj * vec4f(world, 1.0), uv, b, cell, world, vec3u(i, quad, view));
}

// The corner of a vertex: of quad `vertex / 4` in a quad list, of instance `instance` otherwise.
fn vertex_corner(vertex: u32, instance: u32) -> BillboardCorner {
    if QUAD_LIST {
        let q = quad_vertex(vertex);
        return billboard_corner(q.corner, q.quad);
    }
    return billboard_corner(vertex, instance);
}

@vertex
fn vs_billboard(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> BillboardOut {
    let corner = vertex_corner(v, i);
    return BillboardOut(corner.clip, corner.uv);
}

fn alpha_tested(uv: vec2f) -> vec4f {
    let c = textureSample(billboard_texture, billboard_sampler, uv) * params.tint;
    if params.size.z > 0.0 && c.a < params.size.z {
        discard;
    }
    return c;
}

@fragment
fn fs_billboard(in: BillboardOut) -> @location(0) vec4f {
    return alpha_tested(in.uv);
}

// A billboard casting into a shadow map (techniques.md §12): the card faces the light as it
// faces an eye, and its cut-out shape (alpha below the group's cutoff, or 0.5 for blended
// groups) casts; the depth is the surfaces' caster depth (`shadow_caster_depth`, its slope
// bias included).
struct BillboardCasterOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
    @location(1) world: vec3f,
};

@vertex
fn vs_billboard_caster(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> BillboardCasterOut {
    let corner = vertex_corner(v, i);
    return BillboardCasterOut(corner.clip, corner.uv, corner.world);
}

@fragment
fn fs_billboard_caster(in: BillboardCasterOut) -> @builtin(frag_depth) f32 {
    let depth = shadow_caster_depth(in.clip.z);
    let c = textureSample(billboard_texture, billboard_sampler, in.uv) * params.tint;
    if c.a < select(0.5, params.size.z, params.size.z > 0.0) {
        discard;
    }
    return depth;
}

// The pixel probe (`render::probe`, techniques.md §7 and §8): the nearest billboard
// fragment at the probed pixels, and what it read. Its depth test keeps the nearest
// fragment that covers the pixel: one the frame does not discard (the alpha test) and, in a
// blended group (BLENDED, a pipeline constant), one whose alpha is not 0. It writes record
// `frame.light_count.z` (`frame::cards::card_record`) as bits into an RGBA32Uint
// target: 0: the group's tag (`params.anchor.z`), instance, quad, atlas view; 1: uv,
// window depth; 2: the texture's filtered sample, before the tint; 3: the instance's
// centre; 4: the fragment's world position. The count entry point adds 1 a covering
// fragment into a float target (additive blending, no depth writes): the layers at the pixel.
override BLENDED: bool = false;

struct BillboardProbeOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
    @location(1) world: vec3f,
    @location(2) @interpolate(flat) centre: vec3f,
    @location(3) @interpolate(flat) ids: vec3u,
};

@vertex
fn vs_billboard_probe(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> BillboardProbeOut {
    let corner = vertex_corner(v, i);
    return BillboardProbeOut(corner.clip, corner.uv, corner.world, centres[corner.ids.x].xyz, corner.ids);
}

// The texel a probed fragment read, or a discard where the frame draws nothing.
fn probed_texel(uv: vec2f) -> vec4f {
    let texel = textureSample(billboard_texture, billboard_sampler, uv);
    let c = texel * params.tint;
    if (params.size.z > 0.0 && c.a < params.size.z) || (BLENDED && c.a <= 0.0) {
        discard;
    }
    return texel;
}

@fragment
fn fs_billboard_probe(in: BillboardProbeOut) -> @location(0) vec4u {
    let texel = probed_texel(in.uv);
    var r: vec4f;
    switch frame.light_count.z {
        case 0u: {
            r = vec4f(params.anchor.z, vec3f(in.ids));
        }
        case 1u: {
            r = vec4f(in.uv, in.clip.z, 1.0);
        }
        case 2u: {
            r = texel;
        }
        case 3u: {
            r = vec4f(in.centre, 1.0);
        }
        default: {
            r = vec4f(in.world, 1.0);
        }
    }
    return bitcast<vec4u>(r);
}

@fragment
fn fs_billboard_count(in: BillboardProbeOut) -> @location(0) vec4f {
    _ = probed_texel(in.uv);
    return vec4f(1.0);
}

// The "billboard bases" debug view: its own entry points, so the normal path carries no
// extra varyings. Right (left half) and up (right half) as colours.
struct BillboardBasisOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
    @location(1) right: vec3f,
    @location(2) up: vec3f,
};

@vertex
fn vs_billboard_bases(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> BillboardBasisOut {
    let corner = vertex_corner(v, i);
    return BillboardBasisOut(corner.clip, corner.uv, corner.basis.right, corner.basis.up);
}

@fragment
fn fs_billboard_bases(in: BillboardBasisOut) -> @location(0) vec4f {
    let c = alpha_tested(in.uv);
    return vec4f(select(in.up, in.right, in.uv.x < 0.5) * 0.5 + vec3f(0.5), c.a);
}

// The "impostor cells" debug view: each impostor coloured by the atlas cell it shows,
// ((column + 0.5) / cells, (row + 0.5) / cells, 1), inside the captured silhouette.
struct ImpostorCellOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
    @location(1) @interpolate(flat) cell: vec2u,
};

@vertex
fn vs_impostor_cells(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> ImpostorCellOut {
    let corner = vertex_corner(v, i);
    return ImpostorCellOut(corner.clip, corner.uv, corner.cell);
}

@fragment
fn fs_impostor_cells(in: ImpostorCellOut) -> @location(0) vec4f {
    let c = alpha_tested(in.uv);
    let cells = f32(max(ATLAS_CELLS, 1u));
    return vec4f((vec2f(in.cell) + vec2f(0.5)) / cells, 1.0, c.a);
}

// Sprites: 2D quads in pixels, mapped 1:1 (top-left origin, y down).
struct SpriteRect {
    // xy: top-left pixel; zw: size in pixels.
    rect: vec4f,
};

@group(1) @binding(4) var<uniform> sprite: SpriteRect;

@vertex
fn vs_sprite(@builtin(vertex_index) v: u32) -> BillboardOut {
    let c = quad_corner(v);
    let pixel = sprite.rect.xy + c * sprite.rect.zw;
    let ndc = vec2f(pixel.x / frame.viewport.x * 2.0 - 1.0, 1.0 - pixel.y / frame.viewport.y * 2.0);
    var out: BillboardOut;
    out.clip = vec4f(ndc, 0.0, 1.0);
    out.uv = c;
    return out;
}

@fragment
fn fs_sprite(in: BillboardOut) -> @location(0) vec4f {
    return textureSample(billboard_texture, billboard_sampler, in.uv);
}
