// Normal mapping (techniques.md §5). CPU twins in `techniques/normal_map/mod.rs`.

// N = normalize(2 texel - 1); two channels: z = sqrt(1 - x^2 - y^2).
fn decode_normal(texel: vec3f, two_channel: bool) -> vec3f {
    var t = texel * 2.0 - 1.0;
    if two_channel {
        t.z = sqrt(max(1.0 - t.x * t.x - t.y * t.y, 0.0));
    }
    let len = length(t);
    if len < 1e-8 {
        return vec3f(0.0, 0.0, 1.0);
    }
    return t / len;
}

// decode_normal without its normalisation, for callers that normalise after a linear
// transform (the direction is the same, a square root and three divisions cheaper);
// a zero texel still decodes to +z.
fn decode_normal_direction(texel: vec3f, two_channel: bool) -> vec3f {
    var t = texel * 2.0 - 1.0;
    if two_channel {
        t.z = sqrt(max(1.0 - t.x * t.x - t.y * t.y, 0.0));
    }
    return select(t, vec3f(0.0, 0.0, 1.0), dot(t, t) < 1e-16);
}

// Tangent space -> world: N = normalize(T x + B y + n z).
fn tangent_to_world(t: vec3f, tangent: vec3f, bitangent: vec3f, n: vec3f) -> vec3f {
    return unit(tangent * t.x + bitangent * t.y + n * t.z);
}
