// Billboard orientation (techniques.md §7), shared by billboards, impostors and particles.
// CPU twin: `techniques::billboard::billboard_basis`.

struct Basis {
    right: vec3f,
    up: vec3f,
    normal: vec3f,
};

fn keep_normal(n: vec3f, u: vec3f, fallback_up: vec3f) -> Basis {
    var r = cross(u, n);
    if dot(r, r) < 1e-12 {
        r = cross(fallback_up, n);
    }
    r = normalize(r);
    return Basis(r, cross(n, r), n);
}

// r = normalize(u x n), u' = n x r (n kept); axial: u kept, n' = n - (n.u)u.
fn billboard_basis(mode: u32, centre: vec3f, eye: vec3f, forward: vec3f, cam_up: vec3f, axis: vec3f) -> Basis {
    let towards_viewer = -forward;
    switch mode {
        case 0u: {
            return keep_normal(towards_viewer, cam_up, axis);
        }
        case 1u: {
            return keep_normal(towards_viewer, axis, cam_up);
        }
        case 2u: {
            var n = eye - centre;
            if dot(n, n) < 1e-12 {
                n = towards_viewer;
            }
            return keep_normal(normalize(n), axis, cam_up);
        }
        default: {
            let u = normalize(axis);
            let to_eye = eye - centre;
            var n = to_eye - dot(to_eye, u) * u;
            if dot(n, n) < 1e-12 {
                n = towards_viewer - dot(towards_viewer, u) * u;
            }
            n = normalize(n);
            return Basis(cross(u, n), u, n);
        }
    }
}

fn quad_corner(v: u32) -> vec2f {
    var corners = array<vec2f, 6>(
        vec2f(0.0, 0.0), vec2f(1.0, 0.0), vec2f(1.0, 1.0),
        vec2f(0.0, 0.0), vec2f(1.0, 1.0), vec2f(0.0, 1.0),
    );
    return corners[v % 6u];
}

// Corner of a quad drawn as a 4-vertex triangle strip: (0,0), (1,0), (0,1), (1,1).
fn strip_corner(v: u32) -> vec2f {
    return vec2f(f32(v & 1u), f32((v >> 1u) & 1u));
}

// The quad and the corner (0..4, as `strip_corner` numbers them) of a vertex of an indexed
// quad list (`gpu::QuadIndices`: vertex 4·quad + corner).
struct QuadVertex {
    quad: u32,
    corner: u32,
};

fn quad_vertex(vertex: u32) -> QuadVertex {
    return QuadVertex(vertex >> 2u, vertex & 3u);
}


// The camera's right, up and forward vectors in world space (rows of the view matrix).
struct CameraAxes {
    right: vec3f,
    up: vec3f,
    forward: vec3f,
};

fn camera_axes() -> CameraAxes {
    return CameraAxes(
        vec3f(frame.view[0].x, frame.view[1].x, frame.view[2].x),
        vec3f(frame.view[0].y, frame.view[1].y, frame.view[2].y),
        -vec3f(frame.view[0].z, frame.view[1].z, frame.view[2].z),
    );
}
