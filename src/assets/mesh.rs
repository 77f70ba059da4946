//! CPU triangle meshes: procedural shapes and MikkTSpace tangents.
//!
//! Convention: counter-clockwise front faces (seen from outside), right-handed, +Y up.

use std::f32::consts::{PI, TAU};

/// One vertex as the GPU reads it (interleaved, 48 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// Object-space position.
    pub position: [f32; 3],
    /// Object-space unit normal.
    pub normal: [f32; 3],
    /// Texture coordinates (v down, as images are stored).
    pub uv: [f32; 2],
    /// Tangent (xyz, along +u) and handedness sign `w` so that `bitangent = w * (n × t)`
    /// points up the image (along -v), as the glTF specification defines it: a normal
    /// map's green channel is the component along the bitangent.
    pub tangent: [f32; 4],
}

/// An indexed triangle list.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
    /// Per-vertex colour and second UV set, one per vertex, or empty: meshes from files
    /// with `COLOR_0` or `TEXCOORD_1` (a second vertex buffer; other meshes do not pay
    /// for it).
    pub extra: Vec<VertexExtra>,
}

/// What some files' vertices carry beyond [`Vertex`] (a second, 24-byte vertex stream).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VertexExtra {
    /// glTF's `COLOR_0` (linear RGBA, multiplied with the base colour); white without it.
    pub color: [f32; 4],
    /// glTF's `TEXCOORD_1` (v down, as images are stored); `TEXCOORD_0` without it.
    pub uv1: [f32; 2],
}

/// Appends `mesh` to `to`, keeping the second vertex stream whole: when only one of them
/// has one, the other's vertices get the stand-ins (white, `uv1 = uv`).
pub(crate) fn append_mesh(to: &mut Mesh, mesh: &Mesh) {
    let base = to.vertices.len() as u32;
    if !mesh.extra.is_empty() && to.extra.is_empty() && !to.vertices.is_empty() {
        to.extra = to.vertices.iter().map(VertexExtra::plain).collect();
    }
    if !to.extra.is_empty() {
        if mesh.extra.is_empty() {
            to.extra
                .extend(mesh.vertices.iter().map(VertexExtra::plain));
        } else {
            to.extra.extend_from_slice(&mesh.extra);
        }
    } else if !mesh.extra.is_empty() {
        to.extra = mesh.extra.clone();
    }
    to.vertices.extend_from_slice(&mesh.vertices);
    to.indices.extend(mesh.indices.iter().map(|i| base + i));
}

impl VertexExtra {
    /// The stand-in of a vertex without them: white, its first UV set.
    pub fn plain(v: &Vertex) -> Self {
        VertexExtra {
            color: [1.0; 4],
            uv1: v.uv,
        }
    }
}

/// Why a mesh is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// No triangles at all.
    #[error("the mesh has no triangles")]
    Empty,
    /// The index count is not a multiple of three.
    #[error("index count {0} is not a multiple of 3")]
    NotTriangles(usize),
    /// An index points past the vertex array.
    #[error("index {index} is out of range (the mesh has {count} vertices)")]
    IndexOutOfRange {
        /// The bad index.
        index: u32,
        /// The vertex count.
        count: usize,
    },
    /// A position, normal or UV is NaN or infinite.
    #[error("vertex {0} has a non-finite attribute")]
    NonFinite(usize),
    /// The second vertex stream does not have one entry per vertex.
    #[error("{0} colours / second UVs for {1} vertices")]
    ExtraCount(usize, usize),
}

impl Mesh {
    /// Checks the mesh can be drawn: triangles, indices in range, finite attributes.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.indices.is_empty() || self.vertices.is_empty() {
            return Err(MeshError::Empty);
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err(MeshError::NotTriangles(self.indices.len()));
        }
        if let Some(&index) = self
            .indices
            .iter()
            .find(|&&i| i as usize >= self.vertices.len())
        {
            return Err(MeshError::IndexOutOfRange {
                index,
                count: self.vertices.len(),
            });
        }
        if let Some(i) = self.vertices.iter().position(|v| {
            !v.position
                .iter()
                .chain(&v.normal)
                .chain(&v.uv)
                .all(|x| x.is_finite())
        }) {
            return Err(MeshError::NonFinite(i));
        }
        if !self.extra.is_empty() && self.extra.len() != self.vertices.len() {
            return Err(MeshError::ExtraCount(self.extra.len(), self.vertices.len()));
        }
        if let Some(i) = self
            .extra
            .iter()
            .position(|e| !e.color.iter().chain(&e.uv1).all(|x| x.is_finite()))
        {
            return Err(MeshError::NonFinite(i));
        }
        Ok(())
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (glam::Vec3, glam::Vec3) {
        let mut lo = glam::Vec3::splat(f32::INFINITY);
        let mut hi = glam::Vec3::splat(f32::NEG_INFINITY);
        for v in &self.vertices {
            let p = glam::Vec3::from(v.position);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo, hi)
    }

    fn push(&mut self, position: glam::Vec3, normal: glam::Vec3, uv: [f32; 2]) -> u32 {
        self.vertices.push(Vertex {
            position: position.into(),
            normal: normal.normalize_or_zero().into(),
            uv,
            tangent: [1.0, 0.0, 0.0, 1.0],
        });
        (self.vertices.len() - 1) as u32
    }

    /// A grid of `(s+1)²` vertices over a rectangle of `size_x` × `size_z` in the XZ plane
    /// (y = 0, normal +Y), `s = subdivisions` quads per side; UVs 0..1 with u along +X and
    /// v along +Z.
    pub fn plane(size_x: f32, size_z: f32, subdivisions: u32) -> Mesh {
        let s = subdivisions.max(1);
        let mut m = Mesh::default();
        for j in 0..=s {
            for i in 0..=s {
                let u = i as f32 / s as f32;
                let v = j as f32 / s as f32;
                let p = glam::vec3((u - 0.5) * size_x, 0.0, (v - 0.5) * size_z);
                m.push(p, glam::Vec3::Y, [u, v]);
            }
        }
        let row = s + 1;
        for j in 0..s {
            for i in 0..s {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                // Seen from +Y: a(-x,-z) c(-x,+z) d(+x,+z) is counter-clockwise.
                m.indices.extend_from_slice(&[a, c, d, a, d, b]);
            }
        }
        m.generate_tangents();
        m
    }

    /// An axis-aligned cube of side `size`, centred at the origin, 4 vertices per face.
    pub fn cube(size: f32) -> Mesh {
        let h = size * 0.5;
        let mut m = Mesh::default();
        // (normal, u axis, v axis): u × v... chosen so each face is CCW from outside.
        let faces = [
            (glam::Vec3::X, glam::Vec3::NEG_Z, glam::Vec3::NEG_Y),
            (glam::Vec3::NEG_X, glam::Vec3::Z, glam::Vec3::NEG_Y),
            (glam::Vec3::Y, glam::Vec3::X, glam::Vec3::Z),
            (glam::Vec3::NEG_Y, glam::Vec3::X, glam::Vec3::NEG_Z),
            (glam::Vec3::Z, glam::Vec3::X, glam::Vec3::NEG_Y),
            (glam::Vec3::NEG_Z, glam::Vec3::NEG_X, glam::Vec3::NEG_Y),
        ];
        for (n, du, dv) in faces {
            let base = m.vertices.len() as u32;
            for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                let p = (n + du * (u * 2.0 - 1.0) + dv * (v * 2.0 - 1.0)) * h;
                m.push(p, n, [u, v]);
            }
            // Triangle (0, 2, 1) is CCW from outside when du × dv points inward (-n),
            // which the table above guarantees with v pointing "down" in image terms.
            let tri = if du.cross(dv).dot(n) < 0.0 {
                [0, 2, 1, 1, 2, 3]
            } else {
                [0, 1, 2, 1, 3, 2]
            };
            m.indices.extend(tri.iter().map(|i| base + i));
        }
        m.generate_tangents();
        m
    }

    /// A UV sphere of `radius` with `segments` around the Y axis and `rings` from pole to pole.
    pub fn uv_sphere(radius: f32, segments: u32, rings: u32) -> Mesh {
        let (seg, rings) = (segments.max(3), rings.max(2));
        let mut m = Mesh::default();
        for j in 0..=rings {
            let v = j as f32 / rings as f32;
            let theta = v * PI;
            for i in 0..=seg {
                let u = i as f32 / seg as f32;
                let phi = u * TAU;
                let n = glam::vec3(
                    theta.sin() * phi.sin(),
                    theta.cos(),
                    theta.sin() * phi.cos(),
                );
                m.push(n * radius, n, [u, v]);
            }
        }
        let row = seg + 1;
        for j in 0..rings {
            for i in 0..seg {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                if j != 0 {
                    m.indices.extend_from_slice(&[a, c, b]);
                }
                if j != rings - 1 {
                    m.indices.extend_from_slice(&[b, c, d]);
                }
            }
        }
        m.generate_tangents();
        m
    }

    /// A torus around the Y axis: ring radius `major`, tube radius `minor`.
    pub fn torus(major: f32, minor: f32, segments: u32, sides: u32) -> Mesh {
        let (seg, sides) = (segments.max(3), sides.max(3));
        let mut m = Mesh::default();
        for j in 0..=seg {
            let u = j as f32 / seg as f32;
            let phi = u * TAU;
            let ring_dir = glam::vec3(phi.sin(), 0.0, phi.cos());
            for i in 0..=sides {
                let v = i as f32 / sides as f32;
                let theta = v * TAU;
                let n = ring_dir * theta.cos() + glam::Vec3::Y * theta.sin();
                let p = ring_dir * major + n * minor;
                m.push(p, n, [u, v]);
            }
        }
        let row = sides + 1;
        for j in 0..seg {
            for i in 0..sides {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                // `c` is the next step in u (+phi, screen right seen from outside) and
                // `b` the next in v (+theta, up on the outer equator): (a, c, b) is
                // counter-clockwise from outside.
                m.indices.extend_from_slice(&[a, c, b, b, c, d]);
            }
        }
        m.generate_tangents();
        m
    }

    /// A capped cylinder along Y, centred at the origin.
    pub fn cylinder(radius: f32, height: f32, segments: u32) -> Mesh {
        let seg = segments.max(3);
        let mut m = Mesh::default();
        let h = height * 0.5;
        for i in 0..=seg {
            let u = i as f32 / seg as f32;
            let phi = u * TAU;
            let n = glam::vec3(phi.sin(), 0.0, phi.cos());
            m.push(n * radius + glam::Vec3::Y * h, n, [u, 0.0]);
            m.push(n * radius - glam::Vec3::Y * h, n, [u, 1.0]);
        }
        for i in 0..seg {
            let a = i * 2;
            let (b, c, d) = (a + 1, a + 2, a + 3);
            m.indices.extend_from_slice(&[a, b, c, c, b, d]);
        }
        for (y, n) in [(h, glam::Vec3::Y), (-h, glam::Vec3::NEG_Y)] {
            let centre = m.push(glam::vec3(0.0, y, 0.0), n, [0.5, 0.5]);
            let first = m.vertices.len() as u32;
            for i in 0..=seg {
                let phi = i as f32 / seg as f32 * TAU;
                let (s, c) = phi.sin_cos();
                m.push(
                    glam::vec3(s * radius, y, c * radius),
                    n,
                    [0.5 + 0.5 * s, 0.5 - 0.5 * c],
                );
            }
            for i in 0..seg {
                let (a, b) = (first + i, first + i + 1);
                if n.y > 0.0 {
                    m.indices.extend_from_slice(&[centre, a, b]);
                } else {
                    m.indices.extend_from_slice(&[centre, b, a]);
                }
            }
        }
        m.generate_tangents();
        m
    }

    /// A low-poly tree of height `height`, standing on the origin: a cylinder trunk under a
    /// canopy of two stacked spheres (one mesh, so it can be captured as an impostor).
    pub fn tree(height: f32, segments: u32) -> Mesh {
        let seg = segments.clamp(6, 256);
        let h = height.max(1e-3);
        let mut parts = vec![
            (
                Mesh::cylinder(0.06 * h, 0.45 * h, seg),
                glam::vec3(0.0, 0.225 * h, 0.0),
                glam::Vec3::ONE,
            ),
            (
                Mesh::uv_sphere(0.28 * h, seg, seg / 2),
                glam::vec3(0.0, 0.55 * h, 0.0),
                glam::vec3(1.0, 0.85, 1.0),
            ),
            (
                Mesh::uv_sphere(0.2 * h, seg, seg / 2),
                glam::vec3(0.0, 0.8 * h, 0.0),
                glam::vec3(1.0, 0.9, 1.0),
            ),
        ];
        let mut m = Mesh::default();
        for (part, offset, scale) in parts.drain(..) {
            let base = m.vertices.len() as u32;
            m.vertices.extend(part.vertices.iter().map(|v| {
                let n = (glam::Vec3::from(v.normal) / scale).normalize_or(glam::Vec3::Y);
                Vertex {
                    position: (glam::Vec3::from(v.position) * scale + offset).into(),
                    normal: n.into(),
                    ..*v
                }
            }));
            m.indices.extend(part.indices.iter().map(|i| base + i));
        }
        m.generate_tangents();
        m
    }

    /// Replaces every vertex normal by the area-weighted average of the normals of the
    /// triangles that use it (for files that store no normals).
    pub fn compute_smooth_normals(&mut self) {
        let mut acc = vec![glam::Vec3::ZERO; self.vertices.len()];
        for t in self.indices.chunks_exact(3) {
            let p =
                [t[0], t[1], t[2]].map(|i| glam::Vec3::from(self.vertices[i as usize].position));
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            for &i in t {
                acc[i as usize] += n;
            }
        }
        for (v, n) in self.vertices.iter_mut().zip(acc) {
            v.normal = n.normalize_or(glam::Vec3::Y).into();
        }
    }

    /// Removes the triangles that cover no area: a repeated index, or three positions on one
    /// line or point (a zero cross product, as a zero scale makes them). Returns how many
    /// were removed. Nothing can be drawn or given a tangent frame on them.
    pub fn drop_degenerate_triangles(&mut self) -> usize {
        let before = self.indices.len() / 3;
        let vertices = &self.vertices;
        let mut kept = Vec::with_capacity(self.indices.len());
        for t in self.indices.chunks_exact(3) {
            let p = [t[0], t[1], t[2]].map(|i| {
                vertices
                    .get(i as usize)
                    .map(|v| glam::Vec3::from(v.position))
            });
            let [Some(a), Some(b), Some(c)] = p else {
                continue;
            };
            let area2 = (b - a).cross(c - a).length_squared();
            if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && area2 > 0.0 && area2.is_finite() {
                kept.extend_from_slice(t);
            }
        }
        self.indices = kept;
        before - self.indices.len() / 3
    }

    /// Fills every vertex tangent with MikkTSpace (the standard normal-map tangent basis,
    /// `bevy_mikktspace`: a safe implementation that gives the reference code's results)
    /// on glTF's texture coordinates, so the frame is the one a glTF file would carry:
    /// tangent along +u, bitangent `w (n × t)` up the image (green up, the OpenGL
    /// convention of normal maps).
    /// Vertices shared by several triangles take the last triangle's value, which is what
    /// MikkTSpace gives anyway wherever the UV layout is continuous. Vertices MikkTSpace
    /// gives no frame (degenerate UVs with no neighbour to borrow from) keep their tangent.
    pub fn generate_tangents(&mut self) {
        struct Geometry<'a>(&'a mut Mesh);
        impl bevy_mikktspace::Geometry for Geometry<'_> {
            fn num_faces(&self) -> usize {
                self.0.indices.len() / 3
            }
            fn num_vertices_of_face(&self, _face: usize) -> usize {
                3
            }
            fn position(&self, face: usize, vert: usize) -> [f32; 3] {
                self.0.vertices[self.0.indices[face * 3 + vert] as usize].position
            }
            fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
                self.0.vertices[self.0.indices[face * 3 + vert] as usize].normal
            }
            fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
                // MikkTSpace's bitangent follows its +v; glTF's runs up the image, and
                // mappa's v runs down it (as glTF's does): so it is given 1 - v.
                let [u, v] = self.0.vertices[self.0.indices[face * 3 + vert] as usize].uv;
                [u, 1.0 - v]
            }
            fn set_tangent(
                &mut self,
                tangent_space: Option<bevy_mikktspace::TangentSpace>,
                face: usize,
                vert: usize,
            ) {
                if let Some(ts) = tangent_space {
                    let i = self.0.indices[face * 3 + vert] as usize;
                    self.0.vertices[i].tangent = ts.tangent_encoded();
                }
            }
        }
        if self.validate().is_ok() {
            // Failure means degenerate input; tangents then keep their defaults, which
            // normal mapping tolerates.
            let _ = bevy_mikktspace::generate_tangents(&mut Geometry(self));
        }
    }
}

/// Vertex and index counts of a mesh, known before it is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MeshSize {
    /// Vertices.
    pub vertices: u64,
    /// Indices (three a triangle).
    pub indices: u64,
}

impl MeshSize {
    /// The counts of [`Mesh::plane`] with `subdivisions` quads per side.
    pub fn plane(subdivisions: u32) -> Self {
        let s = u64::from(subdivisions.max(1));
        MeshSize {
            vertices: (s + 1) * (s + 1),
            indices: 6 * s * s,
        }
    }

    /// The counts of [`Mesh::cube`].
    pub fn cube() -> Self {
        MeshSize {
            vertices: 24,
            indices: 36,
        }
    }

    /// The counts of [`Mesh::uv_sphere`] (one triangle a quad at each pole).
    pub fn uv_sphere(segments: u32, rings: u32) -> Self {
        let (seg, rings) = (u64::from(segments.max(3)), u64::from(rings.max(2)));
        MeshSize {
            vertices: (rings + 1) * (seg + 1),
            indices: 6 * seg * (rings - 1),
        }
    }

    /// The counts of [`Mesh::torus`].
    pub fn torus(segments: u32, sides: u32) -> Self {
        let (seg, sides) = (u64::from(segments.max(3)), u64::from(sides.max(3)));
        MeshSize {
            vertices: (seg + 1) * (sides + 1),
            indices: 6 * seg * sides,
        }
    }

    /// The counts of [`Mesh::cylinder`]: the side and two capped fans.
    pub fn cylinder(segments: u32) -> Self {
        let seg = u64::from(segments.max(3));
        MeshSize {
            vertices: 2 * (seg + 1) + 2 * (seg + 2),
            indices: 6 * seg + 6 * seg,
        }
    }

    /// The counts of [`Mesh::tree`]: a cylinder and two spheres.
    pub fn tree(segments: u32) -> Self {
        let seg = segments.clamp(6, 256);
        let sphere = MeshSize::uv_sphere(seg, seg / 2);
        let trunk = MeshSize::cylinder(seg);
        MeshSize {
            vertices: trunk.vertices + 2 * sphere.vertices,
            indices: trunk.indices + 2 * sphere.indices,
        }
    }

    /// The counts of a built mesh.
    /// (A vertex with the 24-byte second stream counts as one and a half 48-byte ones.)
    pub fn of(mesh: &Mesh) -> Self {
        MeshSize {
            vertices: (mesh.vertices.len() + mesh.extra.len().div_ceil(2)) as u64,
            indices: mesh.indices.len() as u64,
        }
    }

    /// Triangles.
    pub fn triangles(&self) -> u64 {
        self.indices / 3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle's geometric normal must point the way its vertex normals do
    /// (counter-clockwise front faces seen from outside).
    fn assert_outward_ccw(m: &Mesh) {
        m.validate().unwrap();
        for t in m.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.vertices[i as usize]);
            let (pa, pb, pc) = (
                glam::Vec3::from(a.position),
                glam::Vec3::from(b.position),
                glam::Vec3::from(c.position),
            );
            let geo = (pb - pa).cross(pc - pa);
            if geo.length() < 1e-9 {
                continue;
            }
            let n = glam::Vec3::from(a.normal)
                + glam::Vec3::from(b.normal)
                + glam::Vec3::from(c.normal);
            assert!(geo.dot(n) > 0.0, "triangle {t:?} is wound clockwise");
        }
    }

    #[test]
    fn procedural_meshes_are_valid_and_counter_clockwise() {
        for m in [
            Mesh::plane(2.0, 3.0, 4),
            Mesh::cube(1.0),
            Mesh::uv_sphere(1.0, 16, 8),
            Mesh::torus(1.0, 0.3, 16, 8),
            Mesh::cylinder(0.5, 2.0, 12),
            Mesh::tree(2.0, 12),
        ] {
            assert_outward_ccw(&m);
        }
    }

    #[test]
    fn plane_grid_has_the_requested_density() {
        let m = Mesh::plane(1.0, 1.0, 10);
        assert_eq!(m.vertices.len(), 121);
        assert_eq!(m.triangle_count(), 200);
    }

    #[test]
    fn plane_tangents_follow_u_and_bitangents_run_up_the_image() {
        let m = Mesh::plane(1.0, 1.0, 2);
        for v in &m.vertices {
            let t = glam::Vec4::from(v.tangent);
            assert!((t.truncate() - glam::Vec3::X).length() < 1e-4, "{t}");
            // bitangent = w (n × t) must run up the image (-v), which is -Z here (the
            // grid's v grows along +Z).
            let b = t.w * glam::Vec3::from(v.normal).cross(t.truncate());
            assert!((b + glam::Vec3::Z).length() < 1e-4, "{b}");
        }
    }

    #[test]
    fn sphere_vertices_lie_on_the_sphere() {
        let m = Mesh::uv_sphere(2.5, 12, 6);
        for v in &m.vertices {
            assert!((glam::Vec3::from(v.position).length() - 2.5).abs() < 1e-5);
        }
    }

    #[test]
    fn validation_rejects_bad_meshes() {
        assert_eq!(Mesh::default().validate(), Err(MeshError::Empty));
        let mut m = Mesh::cube(1.0);
        m.indices.push(0);
        assert_eq!(m.validate(), Err(MeshError::NotTriangles(37)));
        let mut m = Mesh::cube(1.0);
        m.indices[0] = 99;
        assert!(matches!(
            m.validate(),
            Err(MeshError::IndexOutOfRange { .. })
        ));
    }

    #[test]
    fn degenerate_triangles_are_dropped_and_tangents_survive_them() {
        let mut m = Mesh::cube(1.0);
        let good = m.triangle_count();
        // A repeated index, three equal positions, three collinear positions.
        let v = m.vertices.len() as u32;
        m.vertices.extend([m.vertices[0]; 3]);
        m.vertices[v as usize + 2].position = [2.0, 2.0, 2.0];
        m.indices.extend([0, 0, 1, v, v, v, v, v + 1, v + 2]);
        m.vertices[v as usize + 1].position = [1.0, 1.0, 1.0];
        m.vertices[v as usize].position = [0.0, 0.0, 0.0];
        assert_eq!(m.drop_degenerate_triangles(), 3);
        assert_eq!(m.triangle_count(), good);
        // Tangent generation of a mesh whose every triangle collapsed does not panic.
        let mut flat = Mesh::cube(1.0);
        for v in &mut flat.vertices {
            v.position = [0.0; 3];
        }
        flat.generate_tangents();
        assert_eq!(flat.drop_degenerate_triangles(), 12);
        assert!(flat.validate().is_err());
    }

    #[test]
    fn mesh_sizes_known_beforehand_are_those_built() {
        let size = |m: &Mesh| MeshSize {
            vertices: m.vertices.len() as u64,
            indices: m.indices.len() as u64,
        };
        for s in [1, 2, 7] {
            assert_eq!(size(&Mesh::plane(1.0, 1.0, s)), MeshSize::plane(s));
        }
        assert_eq!(size(&Mesh::cube(1.0)), MeshSize::cube());
        for (seg, rings) in [(3, 2), (8, 5), (33, 17)] {
            assert_eq!(
                size(&Mesh::uv_sphere(1.0, seg, rings)),
                MeshSize::uv_sphere(seg, rings)
            );
            assert_eq!(
                size(&Mesh::torus(1.0, 0.3, seg, rings + 1)),
                MeshSize::torus(seg, rings + 1)
            );
            assert_eq!(
                size(&Mesh::cylinder(1.0, 1.0, seg)),
                MeshSize::cylinder(seg)
            );
        }
        for seg in [3, 6, 13, 300] {
            assert_eq!(size(&Mesh::tree(2.0, seg)), MeshSize::tree(seg));
        }
    }
}
