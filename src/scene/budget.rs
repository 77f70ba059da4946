//! What a scene may cost, charged before the work is done.
//!
//! A scene file is small; what it asks for need not be (a 32 KB PNG whose header says
//! 16384², a plane of 2048² quads, a glTF index buffer instanced by a thousand nodes). The
//! loader charges every item to a [`Budget`] from what the files *declare* (image sizes read
//! from their headers, mesh sizes from their parameters or accessor counts) before anything
//! is decoded or built, and refuses the scene once the total passes the limit, naming the
//! total and the largest items. [`super::SceneData::check_memory`] re-checks the prepared
//! scene afterwards from what was actually built.

use crate::assets::{ColorSpace, Image};

/// The most triangles a scene's meshes may have together: every frame draws them (and each
/// probe face and mirror view once more), and loading builds their normals and tangents.
/// Measured on lavapipe at 64×48: see `docs/scene-format.md` ("Untrusted files and limits").
pub const MAX_SCENE_TRIANGLES: u64 = 4 << 20;

/// Bytes a texture of `decoded` CPU bytes takes once prepared: the CPU copy and the GPU
/// texture, each with a full mip chain (a third more).
pub fn texture_bytes(decoded: u64) -> u64 {
    2 * (decoded + decoded / 3)
}

/// Bytes of a mesh of `vertices` and `indices` (CPU and GPU copies, 48-byte vertices and
/// 32-bit indices).
pub fn mesh_bytes(vertices: u64, indices: u64) -> u64 {
    2 * (vertices * 48 + indices * 4)
}

/// The running total of a scene's declared cost against its limit.
#[derive(Debug)]
pub struct Budget {
    limit: u64,
    used: u64,
    items: Vec<(String, u64)>,
}

impl Budget {
    /// An empty budget of `limit` bytes.
    pub fn new(limit: u64) -> Self {
        Budget {
            limit,
            used: 0,
            items: Vec::new(),
        }
    }

    /// Bytes still free.
    pub fn remaining(&self) -> u64 {
        self.limit.saturating_sub(self.used)
    }

    /// Charges `bytes` for `what` (a field path such as `textures.grass.path`), or refuses
    /// with the total and the largest items when the limit would be passed.
    pub fn charge(&mut self, what: &str, bytes: u64) -> Result<(), String> {
        let total = self.used.saturating_add(bytes);
        self.items.push((what.to_string(), bytes));
        if total > self.limit {
            let mut largest: Vec<&(String, u64)> = self.items.iter().collect();
            largest.sort_by_key(|item| std::cmp::Reverse(item.1));
            let named: Vec<String> = largest
                .iter()
                .take(3)
                .map(|(w, b)| format!("{w} {}", size_text(*b)))
                .collect();
            return Err(format!(
                "{what}: the scene would need {} of memory, over mappa's limit of {} (largest: {})",
                size_text(total),
                size_text(self.limit),
                named.join(", ")
            ));
        }
        self.used = total;
        Ok(())
    }
}

/// A byte count for messages: `1.0 GiB`, `12 MiB`, `300 KiB`, `12 bytes`.
pub fn size_text(bytes: u64) -> String {
    const GIB: u64 = 1 << 30;
    const MIB: u64 = 1 << 20;
    if bytes >= GIB {
        format!("{:.1} GiB", bytes as f64 / GIB as f64)
    } else if bytes >= MIB {
        format!("{} MiB", bytes.div_ceil(MIB))
    } else if bytes >= 1024 {
        format!("{} KiB", bytes.div_ceil(1024))
    } else {
        format!("{bytes} bytes")
    }
}

/// Decoded images of one scene load, by resolved file and colour space: a file that several
/// textures or cube faces name is decoded once.
#[derive(Default)]
pub struct ImageCache {
    decoded: Vec<((std::path::PathBuf, ColorSpace), Image)>,
}

impl ImageCache {
    /// The image decoded earlier from `file` in `space`.
    pub fn get(&self, file: &std::path::Path, space: ColorSpace) -> Option<&Image> {
        self.decoded
            .iter()
            .find(|((f, s), _)| f == file && *s == space)
            .map(|(_, i)| i)
    }

    /// Keeps `image`, decoded from `file` in `space`.
    pub fn insert(&mut self, file: std::path::PathBuf, space: ColorSpace, image: Image) {
        self.decoded.push(((file, space), image));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refusal_names_the_total_and_the_largest_items() {
        let mut b = Budget::new(100 << 20);
        b.charge("textures.a.path", 10 << 20).unwrap();
        b.charge("textures.b.path", 60 << 20).unwrap();
        let e = b.charge("objects[0].mesh", 40 << 20).unwrap_err();
        assert!(
            e.starts_with("objects[0].mesh: the scene would need 110 MiB"),
            "{e}"
        );
        assert!(
            e.contains(
                "largest: textures.b.path 60 MiB, objects[0].mesh 40 MiB, textures.a.path 10 MiB"
            ),
            "{e}"
        );
        assert_eq!(b.remaining(), 30 << 20);
    }
}
