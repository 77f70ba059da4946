//! Live reload: a scene file watched by its modification time. A good edit replaces the
//! scene; a bad one is reported and the last good scene stays.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::error::Result;
use crate::scene::{SceneData, load_scene_file};

/// What a poll found.
#[derive(Debug)]
pub enum Reload {
    /// The file did not change.
    Unchanged,
    /// It changed and loads: the new scene.
    Loaded(Box<SceneData>),
    /// It changed and does not load: the error (the previous scene should stay).
    Failed(crate::Error),
}

/// Watches one scene file.
#[derive(Debug)]
pub struct SceneWatcher {
    path: PathBuf,
    allow_outside_assets: bool,
    /// The glTF file's camera to view from (`mappa view model.glb --camera N`).
    camera: Option<usize>,
    seen: Option<SystemTime>,
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

impl SceneWatcher {
    /// Starts watching `path` from its current state (the first poll reports no change).
    pub fn new(path: &Path, allow_outside_assets: bool) -> Self {
        SceneWatcher {
            path: path.to_path_buf(),
            allow_outside_assets,
            camera: None,
            seen: modified(path),
        }
    }

    /// Loads a glTF file from its camera `camera` (each reload too).
    pub fn with_camera(mut self, camera: Option<usize>) -> Self {
        self.camera = camera;
        self
    }

    /// The file watched.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Loads the file now.
    pub fn load(&self) -> Result<SceneData> {
        match self.camera {
            Some(n) => {
                crate::scene::load_model_file(&self.path, self.allow_outside_assets, Some(n))
            }
            None => load_scene_file(&self.path, self.allow_outside_assets),
        }
    }

    /// Checks the file; when its modification time changed, loads it.
    pub fn poll(&mut self) -> Reload {
        let now = modified(&self.path);
        if now == self.seen {
            return Reload::Unchanged;
        }
        self.seen = now;
        match self.load() {
            Ok(data) => Reload::Loaded(Box::new(data)),
            Err(e) => Reload::Failed(e),
        }
    }
}
