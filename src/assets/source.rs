//! Where a scene's asset files come from, and the rule that keeps them inside its folder.

use std::path::{Component, Path, PathBuf};

use crate::error::{Error, Result};

/// The root that relative asset paths in a scene resolve against.
#[derive(Debug, Clone)]
pub enum AssetRoot {
    /// A folder on disk (the scene file's folder).
    Dir {
        /// The folder.
        root: PathBuf,
        /// Accept paths that leave `root` (`--allow-outside-assets`).
        allow_outside: bool,
    },
    /// Files compiled into the binary (built-in scenes), by name.
    Embedded(&'static [(&'static str, &'static [u8])]),
}

impl AssetRoot {
    /// The path of `rel` as shown in messages.
    pub fn display_path(&self, rel: &str) -> PathBuf {
        match self {
            AssetRoot::Dir { root, .. } => root.join(rel),
            AssetRoot::Embedded(_) => PathBuf::from(format!("<built-in>/{rel}")),
        }
    }

    /// Checks that `rel` stays inside the root and returns the full path. The message of the
    /// error (a plain string) is meant to be placed at the field that named the path.
    pub fn resolve(&self, rel: &str) -> std::result::Result<PathBuf, String> {
        match self {
            AssetRoot::Embedded(files) => {
                if files.iter().any(|(name, _)| *name == rel) {
                    Ok(self.display_path(rel))
                } else {
                    Err(format!("no built-in asset named {rel:?}"))
                }
            }
            AssetRoot::Dir {
                root,
                allow_outside,
            } => {
                if rel.is_empty() {
                    return Err("empty asset path".into());
                }
                let path = Path::new(rel);
                let full = root.join(path);
                if *allow_outside {
                    return Ok(full);
                }
                let mut depth = 0i32;
                for c in path.components() {
                    match c {
                        Component::Normal(_) => depth += 1,
                        Component::CurDir => {}
                        Component::ParentDir => {
                            depth -= 1;
                            if depth < 0 {
                                return Err(format!(
                                    "asset path {rel:?} leaves the scene's folder; \
                                     pass --allow-outside-assets to permit it"
                                ));
                            }
                        }
                        Component::RootDir | Component::Prefix(_) => {
                            return Err(format!(
                                "asset path {rel:?} is absolute; expected a path relative to \
                                 the scene's folder (or pass --allow-outside-assets)"
                            ));
                        }
                    }
                }
                // A symbolic link may still point outside: compare the real paths.
                if let (Ok(real_root), Ok(real)) = (root.canonicalize(), full.canonicalize())
                    && !real.starts_with(&real_root)
                {
                    return Err(format!(
                        "asset path {rel:?} resolves outside the scene's folder (through a link); \
                         pass --allow-outside-assets to permit it"
                    ));
                }
                Ok(full)
            }
        }
    }

    /// Reads the bytes of `rel`, which must already have passed [`AssetRoot::resolve`].
    pub fn read(&self, rel: &str) -> Result<Vec<u8>> {
        match self {
            AssetRoot::Embedded(files) => files
                .iter()
                .find(|(name, _)| *name == rel)
                .map(|(_, bytes)| bytes.to_vec())
                .ok_or_else(|| Error::asset(self.display_path(rel), "no such built-in asset")),
            AssetRoot::Dir { root, .. } => {
                let path = root.join(rel);
                std::fs::read(&path).map_err(|e| Error::io(path, e))
            }
        }
    }

    /// The folder on disk, when there is one.
    pub fn dir(&self) -> Option<&Path> {
        match self {
            AssetRoot::Dir { root, .. } => Some(root),
            AssetRoot::Embedded(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root(allow: bool) -> AssetRoot {
        AssetRoot::Dir {
            root: PathBuf::from("/tmp/scene"),
            allow_outside: allow,
        }
    }

    #[test]
    fn paths_inside_the_folder_are_accepted() {
        assert!(root(false).resolve("tex/a.png").is_ok());
        assert!(root(false).resolve("tex/../a.png").is_ok());
        assert!(root(false).resolve("./a.png").is_ok());
    }

    #[test]
    fn escaping_paths_are_refused_unless_allowed() {
        for bad in ["../a.png", "tex/../../a.png", "/etc/passwd"] {
            let e = root(false).resolve(bad).unwrap_err();
            assert!(e.contains("--allow-outside-assets"), "{e}");
            assert!(root(true).resolve(bad).is_ok());
        }
    }
}
