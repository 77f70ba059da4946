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
    /// Files a user handed over together (dropped or picked in the browser), by name: a
    /// scene's paths resolve only among them.
    Files(std::sync::Arc<Vec<(String, Vec<u8>)>>),
}

impl AssetRoot {
    /// The path of `rel` as shown in messages.
    pub fn display_path(&self, rel: &str) -> PathBuf {
        match self {
            AssetRoot::Dir { root, .. } => root.join(rel),
            AssetRoot::Embedded(_) => PathBuf::from(format!("<built-in>/{rel}")),
            AssetRoot::Files(_) => PathBuf::from(rel),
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
            AssetRoot::Files(files) => {
                if files.iter().any(|(name, _)| name == rel) {
                    Ok(self.display_path(rel))
                } else {
                    let given: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
                    Err(format!(
                        "{rel:?} is not among the files given with the scene ({})",
                        given.join(", ")
                    ))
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
                confine(root, &full, rel)
            }
        }
    }

    /// Reads the bytes of `rel` after holding it to [`AssetRoot::resolve`]'s folder rule. Only
    /// regular files are opened (a FIFO or a device would block or never end), and only up to
    /// [`MAX_ASSET_BYTES`].
    pub fn read(&self, rel: &str) -> Result<Vec<u8>> {
        let path = self
            .resolve(rel)
            .map_err(|m| Error::asset(self.display_path(rel), m))?;
        self.read_resolved(rel, &path)
    }

    /// Reads `rel` once [`AssetRoot::resolve`] gave `path` for it (a caller that needed the
    /// resolved path itself reads through this, so the path is resolved once).
    pub fn read_resolved(&self, rel: &str, path: &Path) -> Result<Vec<u8>> {
        match self {
            AssetRoot::Embedded(files) => files
                .iter()
                .find(|(name, _)| *name == rel)
                .map(|(_, bytes)| bytes.to_vec())
                .ok_or_else(|| Error::asset(path, "no such built-in asset")),
            AssetRoot::Files(files) => files
                .iter()
                .find(|(name, _)| name == rel)
                .map(|(_, bytes)| bytes.clone())
                .ok_or_else(|| Error::asset(path, "not among the files given with the scene")),
            AssetRoot::Dir {
                root,
                allow_outside,
            } => {
                if *allow_outside {
                    read_regular_file(path)
                } else {
                    let real_root = root.canonicalize().map_err(|e| {
                        Error::asset(path, format!("the scene's folder cannot be resolved: {e}"))
                    })?;
                    read_file(path, Some(&real_root))
                }
            }
        }
    }

    /// Reads what a URI inside the asset file `referrer` (a path relative to the root, such
    /// as a glTF file) names: a buffer or an image.
    ///
    /// - `data:` URIs are decoded in memory (base64 or percent-encoded payloads).
    /// - Any other URI with a scheme (`file:`, `http:`, ...) is refused; `file:` is accepted
    ///   only with `--allow-outside-assets`, and a relative `file:` path then resolves
    ///   against `referrer`'s folder.
    /// - A relative reference is percent-decoded once (RFC 3986), its query and fragment
    ///   dropped, resolved against `referrer`'s folder and then held to the same rule as
    ///   the scene's own paths (inside the scene's folder, links resolved).
    ///
    /// The error message names the URI as written and never describes a file outside the
    /// folder (it is not opened).
    pub fn read_uri(&self, referrer: &str, uri: &str) -> std::result::Result<Vec<u8>, String> {
        let shown = escape_for_message(uri);
        if let Some(payload) = strip_prefix_ignore_case(uri, "data:") {
            return decode_data_uri(payload).map_err(|m| format!("URI {shown}: {m}"));
        }
        let folder = Path::new(referrer).parent().unwrap_or(Path::new(""));
        if let Some(scheme) = uri_scheme(uri) {
            let allow_outside = matches!(
                self,
                AssetRoot::Dir {
                    allow_outside: true,
                    ..
                }
            );
            if !scheme.eq_ignore_ascii_case("file") {
                return Err(format!(
                    "URI {shown}: the scheme {scheme:?} is not supported; expected a path \
                     relative to the file or a data: URI"
                ));
            }
            if !allow_outside {
                return Err(format!(
                    "URI {shown}: file: URIs may point anywhere on the machine and are \
                     refused; use a path relative to the file, or pass --allow-outside-assets"
                ));
            }
            let path = file_uri_path(&uri[scheme.len() + 1..])
                .ok_or_else(|| format!("URI {shown}: not a local file: URI"))?;
            let full = match (path.is_absolute(), self.dir()) {
                (true, _) | (false, None) => path,
                (false, Some(root)) => root.join(folder).join(path),
            };
            return read_regular_file(&full).map_err(|e| format!("URI {shown}: {e}"));
        }
        let path_part = uri.split(['?', '#']).next().unwrap_or("");
        let decoded = percent_encoding::percent_decode_str(path_part)
            .decode_utf8()
            .map_err(|_| format!("URI {shown}: not UTF-8 once percent-decoded"))?;
        if decoded.contains('\0') {
            return Err(format!("URI {shown}: contains a NUL character"));
        }
        let rel = folder.join(decoded.as_ref());
        let rel = rel.to_string_lossy();
        let path = self
            .resolve(&rel)
            .map_err(|m| format!("URI {shown}: {m}"))?;
        self.read_resolved(&rel, &path)
            .map_err(|e| format!("URI {shown}: {e}"))
    }

    /// Reads `path` as a file beside `referrer` (an OBJ's `mtllib`, an `.mtl`'s texture):
    /// a plain relative path, not a URI (backslashes, as Windows tools write them, are
    /// folder separators), held to the folder rule like the scene's own paths.
    pub fn read_beside(&self, referrer: &str, path: &str) -> std::result::Result<Vec<u8>, String> {
        let shown = escape_for_message(path);
        if path.contains('\0') {
            return Err(format!("{shown}: contains a NUL character"));
        }
        let folder = Path::new(referrer).parent().unwrap_or(Path::new(""));
        let rel = folder.join(path.replace('\\', "/"));
        let rel = rel.to_string_lossy();
        let real = self.resolve(&rel).map_err(|m| format!("{shown}: {m}"))?;
        self.read_resolved(&rel, &real)
            .map_err(|e| format!("{shown}: {e}"))
    }

    /// The folder on disk, when there is one.
    pub fn dir(&self) -> Option<&Path> {
        match self {
            AssetRoot::Dir { root, .. } => Some(root),
            AssetRoot::Embedded(_) | AssetRoot::Files(_) => None,
        }
    }
}

/// Largest asset file mappa reads (images, meshes, glTF buffers), in bytes.
pub const MAX_ASSET_BYTES: u64 = 1 << 30;

/// Longest file name component accepted (Linux's `NAME_MAX`).
pub const MAX_NAME_BYTES: usize = 255;
/// Longest path accepted, as written and once resolved (Linux's `PATH_MAX`, 4096 with its NUL).
pub const MAX_PATH_BYTES: usize = 4095;

/// Holds `full` (the scene folder `root` joined with the relative path `rel`) to the folder
/// rule once links are resolved, and returns its real path, which is what is opened.
///
/// No exception: a path that cannot be resolved (missing, a link loop, a component longer
/// than [`MAX_NAME_BYTES`], a total longer than [`MAX_PATH_BYTES`] as written or as
/// resolved through links) is refused with the reason, never opened unchecked. Hard links
/// are not links in this sense: a hard link inside the folder is a regular file there, and
/// is read (that is the documented boundary).
fn confine(root: &Path, full: &Path, rel: &str) -> std::result::Result<PathBuf, String> {
    let unresolvable = |why: String| {
        format!(
            "asset path {rel:?} cannot be resolved ({why}); a path that cannot be resolved is refused"
        )
    };
    if let Some(long) = full
        .components()
        .map(|c| c.as_os_str().len())
        .find(|&n| n > MAX_NAME_BYTES)
    {
        return Err(unresolvable(format!(
            "a name of {long} bytes; at most {MAX_NAME_BYTES}"
        )));
    }
    if full.as_os_str().len() > MAX_PATH_BYTES {
        return Err(unresolvable(format!(
            "{} bytes long; at most {MAX_PATH_BYTES}",
            full.as_os_str().len()
        )));
    }
    let real_root = root.canonicalize().map_err(|e| {
        format!(
            "the scene's folder {} cannot be resolved: {e}",
            escape_for_message(&root.to_string_lossy())
        )
    })?;
    let real = full
        .canonicalize()
        .map_err(|e| unresolvable(e.to_string()))?;
    if real.as_os_str().len() > MAX_PATH_BYTES {
        return Err(unresolvable(format!(
            "its real path is {} bytes long; at most {MAX_PATH_BYTES}",
            real.as_os_str().len()
        )));
    }
    if !real.starts_with(&real_root) {
        return Err(format!(
            "asset path {rel:?} resolves outside the scene's folder (through a link); \
             pass --allow-outside-assets to permit it"
        ));
    }
    Ok(real)
}

/// Reads a file that must be a regular file (links followed) of at most
/// [`MAX_ASSET_BYTES`]: FIFOs, devices and folders are refused without blocking (the file is
/// opened non-blocking and its type is taken from the open file, not from a path that could
/// change between a check and the open).
pub fn read_regular_file(path: &Path) -> Result<Vec<u8>> {
    read_file(path, None)
}

/// [`read_regular_file`], and where `inside` is given, the open file's own real path (read
/// back from the kernel, `/proc/self/fd`) must lie inside that folder: a link swapped in
/// after [`confine`] checked the path cannot lead the read outside.
fn read_file(path: &Path, inside: Option<&Path>) -> Result<Vec<u8>> {
    use std::io::Read;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // A FIFO's open blocks until a writer comes; non-blocking, it returns at once.
        options.custom_flags(libc::O_NONBLOCK);
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    if !std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .is_file()
    {
        return Err(Error::asset(
            path,
            "not a regular file (a folder, FIFO or device); expected a file",
        ));
    }
    let file = options.open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(Error::asset(
            path,
            "not a regular file (a folder, FIFO or device); expected a file",
        ));
    }
    if let Some(folder) = inside {
        check_open_file_inside(&file, path, folder)?;
    }
    if meta.len() > MAX_ASSET_BYTES {
        return Err(Error::asset(
            path,
            format!(
                "the file is {} bytes; mappa reads files of at most {MAX_ASSET_BYTES} bytes",
                meta.len()
            ),
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_ASSET_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > MAX_ASSET_BYTES {
        return Err(Error::asset(
            path,
            "the file grew past the size limit while read",
        ));
    }
    Ok(bytes)
}

/// Where the kernel can say which file an open descriptor is (Linux), that file must lie in
/// `folder`; a descriptor whose path cannot be read back is refused too.
fn check_open_file_inside(file: &std::fs::File, path: &Path, folder: &Path) -> Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let real = std::fs::read_link(format!("/proc/self/fd/{}", file.as_raw_fd()))
            .map_err(|e| Error::asset(path, format!("the opened file cannot be resolved: {e}")))?;
        if !real.starts_with(folder) {
            return Err(Error::asset(
                path,
                "the opened file lies outside the scene's folder (a link changed while it was \
                 opened)",
            ));
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (file, path, folder);
    Ok(())
}

/// A text with its control characters and bidirectional-override characters escaped
/// (`\u{202e}`), so that a hostile name cannot rewrite the terminal line it is printed on.
pub fn escape_for_message(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if is_hidden_char(c) {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

/// Control characters and the invisible formatting characters that reorder or hide text.
pub fn is_hidden_char(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{feff}')
}

fn strip_prefix_ignore_case<'a>(text: &'a str, prefix: &str) -> Option<&'a str> {
    let head = text.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &text[prefix.len()..])
}

/// The scheme of an absolute URI (RFC 3986: a letter, then letters, digits, `+`, `-`, `.`,
/// then `:`), or `None` for a relative reference. One letter before the colon is taken as a
/// scheme too (`c:/x` is not a relative path either).
fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then_some(scheme)
}

/// The path of a `file:` URI without its scheme (`///abs`, `//localhost/abs`, `/abs` or a
/// relative `rel`), percent-decoded; `None` for another host or a path that is not UTF-8.
fn file_uri_path(rest: &str) -> Option<PathBuf> {
    let path = match rest.strip_prefix("//") {
        Some(after) => {
            let (host, path) = after.split_at(after.find('/')?);
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return None;
            }
            path
        }
        None => rest,
    };
    let path = path.split(['?', '#']).next().unwrap_or("");
    let decoded = percent_encoding::percent_decode_str(path)
        .decode_utf8()
        .ok()?;
    (!decoded.is_empty() && !decoded.contains('\0')).then(|| PathBuf::from(decoded.as_ref()))
}

/// Decodes the part of a `data:` URI after `data:` (RFC 2397): `[mediatype][;base64],data`.
fn decode_data_uri(payload: &str) -> std::result::Result<Vec<u8>, String> {
    use base64::Engine;
    let (header, data) = payload
        .split_once(',')
        .ok_or("a data: URI needs a comma before its data")?;
    if header.to_ascii_lowercase().ends_with(";base64") {
        let compact: String = data.chars().filter(|c| !c.is_ascii_whitespace()).collect();
        base64::engine::general_purpose::STANDARD
            .decode(compact.as_bytes())
            .or_else(|_| {
                base64::engine::general_purpose::STANDARD_NO_PAD.decode(compact.as_bytes())
            })
            .map_err(|e| format!("invalid base64 data: {e}"))
    } else {
        Ok(percent_encoding::percent_decode_str(data).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene folder holding `a.png` and `tex/a.png`, beside `outside.png`.
    fn folder() -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let scene = dir.path().join("scene");
        std::fs::create_dir_all(scene.join("tex")).unwrap();
        for f in [
            scene.join("a.png"),
            scene.join("tex/a.png"),
            dir.path().join("outside.png"),
        ] {
            std::fs::write(f, b"x").unwrap();
        }
        (dir, scene)
    }

    fn root(dir: &Path, allow: bool) -> AssetRoot {
        AssetRoot::Dir {
            root: dir.to_path_buf(),
            allow_outside: allow,
        }
    }

    #[test]
    fn paths_inside_the_folder_are_accepted() {
        let (_dir, scene) = folder();
        for good in ["tex/a.png", "tex/../a.png", "./a.png"] {
            assert!(root(&scene, false).resolve(good).is_ok(), "{good}");
        }
    }

    #[test]
    fn escaping_paths_are_refused_unless_allowed() {
        let (_dir, scene) = folder();
        for bad in ["../outside.png", "tex/../../outside.png", "/etc/passwd"] {
            let e = root(&scene, false).resolve(bad).unwrap_err();
            assert!(e.contains("--allow-outside-assets"), "{e}");
            assert!(root(&scene, true).resolve(bad).is_ok());
        }
    }

    #[test]
    fn a_path_that_cannot_be_resolved_is_refused() {
        let (_dir, scene) = folder();
        let long_name = "n".repeat(MAX_NAME_BYTES + 1);
        let deep = vec!["d"; MAX_PATH_BYTES / 2 + 1].join("/");
        for (bad, why) in [
            ("missing.png", "No such file"),
            (long_name.as_str(), "a name of 256 bytes"),
            (deep.as_str(), "bytes long"),
        ] {
            let e = root(&scene, false).resolve(bad).unwrap_err();
            assert!(e.contains("cannot be resolved") && e.contains(why), "{e}");
        }
    }
}
