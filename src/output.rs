//! Writing results: atomically (temporary file in the same folder, then rename), so a
//! failure never leaves a half-written file behind.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::gpu::RgbaImage;

/// Writes `bytes` to `path` through a temporary sibling file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = write_temporary(path, bytes)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Writes `bytes` to a hidden temporary sibling of `path` (same folder, so a rename moves
/// it into place) and returns the temporary file's path; on failure nothing is left.
fn write_temporary(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::InvalidArgument(format!("{} is not a file path", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(tmp)
}

/// A sequence of files written all or nothing: each is staged in a temporary sibling file,
/// and only [`Sequence::commit`] moves them into place. A sequence dropped before its commit
/// (an error part-way) removes what it staged; a commit that cannot move one file removes the
/// ones it already moved, so a failed command leaves none of its files behind.
#[derive(Default)]
pub struct Sequence {
    staged: Vec<(PathBuf, PathBuf)>,
}

impl Sequence {
    /// Stages `bytes` for `path`.
    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        let tmp = write_temporary(path, bytes)?;
        self.staged.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Encodes `image` as PNG and stages it for `path`.
    pub fn stage_png(&mut self, image: &RgbaImage, path: &Path) -> Result<()> {
        self.stage(path, &png_bytes(image)?)
    }

    /// Moves every staged file into place.
    pub fn commit(mut self) -> Result<()> {
        let staged = std::mem::take(&mut self.staged);
        for (k, (tmp, path)) in staged.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                for (_, moved) in &staged[..k] {
                    let _ = std::fs::remove_file(moved);
                }
                for (left, _) in &staged[k..] {
                    let _ = std::fs::remove_file(left);
                }
                return Err(Error::io(path, e));
            }
        }
        Ok(())
    }
}

impl Drop for Sequence {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

fn png_bytes(image: &RgbaImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgba8(image.clone())
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::InvalidArgument(format!("PNG encoding failed: {e}")))?;
    Ok(bytes)
}

/// Encodes `image` as PNG and writes it atomically.
pub fn write_png_atomic(image: &RgbaImage, path: &Path) -> Result<()> {
    write_atomic(path, &png_bytes(image)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no/such/dir/out.png");
        assert!(write_atomic(&missing, b"x").is_err());
        assert!(!missing.exists());
        let ok = dir.path().join("out.bin");
        write_atomic(&ok, b"abc").unwrap();
        assert_eq!(std::fs::read(&ok).unwrap(), b"abc");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_sequence_is_all_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.bin"), dir.path().join("b.bin"));
        // b's place is taken by a folder: the commit cannot move it, and a goes too.
        std::fs::create_dir(&b).unwrap();
        let mut seq = Sequence::default();
        seq.stage(&a, b"1").unwrap();
        seq.stage(&b, b"2").unwrap();
        assert!(seq.commit().is_err());
        assert!(!a.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // Dropped before its commit: nothing stays.
        let mut seq = Sequence::default();
        seq.stage(&a, b"1").unwrap();
        drop(seq);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        std::fs::remove_dir(&b).unwrap();
        let mut seq = Sequence::default();
        seq.stage(&a, b"1").unwrap();
        seq.stage(&b, b"2").unwrap();
        seq.commit().unwrap();
        assert_eq!(std::fs::read(&b).unwrap(), b"2");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
