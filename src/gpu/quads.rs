//! Many quads in one pass, drawn as indexed triangle lists rather than as instances.
//!
//! Quad `q`'s corners are vertices `4q + k`, `k = 0..4` being the corners (0,0), (1,0),
//! (0,1), (1,1) of `strip_corner` in billboard_basis.wgsl; its two triangles are
//! `(0, 1, 2)` and `(2, 1, 3)`, the winding of a 4-vertex strip. A vertex shader finds its
//! quad and corner in `@builtin(vertex_index)` (`quad_vertex` in billboard_basis.wgsl).
//!
//! Why not instances: Mesa's lavapipe runs the vertex stage once per instance, so a 4-vertex
//! instance fills half of its 8 SIMD lanes and pays a pass through the vertex pipeline of its
//! own. The bench's 100,000 quads at 1920×1080 cost about 50 ms as one indexed list and
//! 63–67 ms as instances while glibc returned lavapipe's per-frame memory to the kernel; with
//! the CLI keeping it (`mallopt`), both cost the same (BENCHMARKS.md, 2026-12-15). One 16-bit
//! index buffer of [`QuadIndices::QUADS_PER_DRAW`] quads serves any count: each draw starts
//! at a base vertex of its own.

use wgpu::util::DeviceExt;

/// The shared index buffer of quad lists (a clone shares the buffer).
#[derive(Clone)]
pub struct QuadIndices {
    buffer: wgpu::Buffer,
}

impl QuadIndices {
    /// Quads of one draw call (their 4 × 16,384 vertices fit 16-bit indices).
    pub const QUADS_PER_DRAW: u32 = 16_384;

    /// The six indices of each of [`QuadIndices::QUADS_PER_DRAW`] quads.
    pub fn indices() -> Vec<u16> {
        (0..Self::QUADS_PER_DRAW as u16)
            .flat_map(|q| {
                let v = 4 * q;
                [v, v + 1, v + 2, v + 2, v + 1, v + 3]
            })
            .collect()
    }

    /// Uploads the index buffer.
    pub fn new(device: &wgpu::Device) -> Self {
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("quad list indices"),
            contents: bytemuck::cast_slice(&Self::indices()),
            usage: wgpu::BufferUsages::INDEX,
        });
        QuadIndices { buffer }
    }

    /// Draws quads `0..count` with the pass's pipeline (a triangle-list one) and bindings.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, count: u32) {
        pass.set_index_buffer(self.buffer.slice(..), wgpu::IndexFormat::Uint16);
        let mut first = 0u32;
        while first < count {
            let quads = (count - first).min(Self::QUADS_PER_DRAW);
            // Base vertices stay below 2^31: counts are capped far lower (4 M particles).
            pass.draw_indexed(0..6 * quads, (4 * first) as i32, 0..1);
            first += quads;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_quad_is_two_triangles_wound_like_a_strip() {
        let corner = |v: u16| [(v & 1) as f32, ((v >> 1) & 1) as f32];
        let idx = QuadIndices::indices();
        assert_eq!(idx.len(), 6 * QuadIndices::QUADS_PER_DRAW as usize);
        assert_eq!(
            *idx.iter().max().unwrap() as u32,
            4 * QuadIndices::QUADS_PER_DRAW - 1
        );
        for (q, tris) in idx.chunks(6).enumerate().step_by(997) {
            let mut covered = 0.0;
            for t in tris.chunks(3) {
                assert!(t.iter().all(|&v| v as usize / 4 == q));
                let [a, b, c] = [corner(t[0] % 4), corner(t[1] % 4), corner(t[2] % 4)];
                // Counter-clockwise in the quad's (right, up) frame, like the strip's.
                let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
                assert!(area > 0.0, "quad {q}: triangle {t:?} is clockwise");
                covered += area;
            }
            assert_eq!(
                covered, 1.0,
                "quad {q}: the two triangles cover the unit square"
            );
        }
    }
}
