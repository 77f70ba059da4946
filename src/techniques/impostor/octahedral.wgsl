// Octahedral map of view directions for impostor atlases (techniques.md §8), y up.
// CPU twins: `techniques::impostor::{octahedral_encode, octahedral_decode, ImpostorAtlas}`.

fn octahedral_sign(v: vec2f) -> vec2f {
    return select(vec2f(-1.0), vec2f(1.0), v >= vec2f(0.0));
}

// p = (d.x, d.z) / |d|₁; the sphere folds d.y < 0 over the corners; the hemisphere clamps
// to d.y >= 0 and turns the diamond by 45° to fill the square. Returns a point of [0, 1]².
fn octahedral_encode(d: vec3f, hemisphere: bool) -> vec2f {
    if hemisphere {
        let h = vec3f(d.x, max(d.y, 0.0), d.z);
        let p = h.xz / max(abs(h.x) + h.y + abs(h.z), 1e-12);
        return vec2f(p.x + p.y, p.x - p.y) * 0.5 + vec2f(0.5);
    }
    var p = d.xz / max(abs(d.x) + abs(d.y) + abs(d.z), 1e-12);
    if d.y < 0.0 {
        p = (vec2f(1.0) - abs(p.yx)) * octahedral_sign(p);
    }
    return p * 0.5 + vec2f(0.5);
}

fn octahedral_decode(uv: vec2f, hemisphere: bool) -> vec3f {
    let f = uv * 2.0 - vec2f(1.0);
    if hemisphere {
        let p = vec2f(f.x + f.y, f.x - f.y) * 0.5;
        return normalize(vec3f(p.x, 1.0 - abs(p.x) - abs(p.y), p.y));
    }
    let y = 1.0 - abs(f.x) - abs(f.y);
    var p = f;
    if y < 0.0 {
        p = (vec2f(1.0) - abs(f.yx)) * octahedral_sign(f);
    }
    return normalize(vec3f(p.x, y, p.y));
}

// The atlas cell (column, row) a direction falls in, of `cells` per side.
fn octahedral_cell(d: vec3f, cells: u32, hemisphere: bool) -> vec2u {
    let uv = clamp(octahedral_encode(d, hemisphere), vec2f(0.0), vec2f(1.0));
    return min(vec2u(uv * f32(cells)), vec2u(cells - 1u));
}
