//! `mappa gallery`: every built-in scene rendered to PNG, plus an `index.html` that shows
//! each with its title, formula and one-line explanation.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::mathml::html_escape;
use crate::output::{write_atomic, write_png_atomic};
use crate::render::Renderer;
use crate::scenes::BUILTIN_SCENES;

/// One rendered scene of the gallery.
#[derive(Debug, Clone)]
pub struct GalleryEntry {
    /// Built-in scene name (also the PNG's stem).
    pub name: String,
    /// Scene title.
    pub title: String,
    /// One-line explanation.
    pub description: String,
    /// The formula shown.
    pub formula: String,
    /// The PNG written.
    pub image: PathBuf,
    /// Its size in pixels.
    pub size: (u32, u32),
}

/// A glTF sample model of the conformance section: mappa's render beside the reference
/// screenshot another viewer made.
#[derive(Debug, Clone)]
pub struct ConformancePair {
    /// The model's folder name.
    pub name: String,
    /// mappa's render.
    pub image: PathBuf,
    /// The reference screenshot, copied beside it.
    pub reference: PathBuf,
    /// The render's size in pixels.
    pub size: (u32, u32),
    /// What the file says that mappa does not draw.
    pub warnings: Vec<String>,
}

/// The HTML page for `entries` (image paths relative to the page): per scene its image
/// (with width, height and alt text), its formula as MathML (no script or CDN: browsers
/// render it natively, offline), its explanation and the command that reproduces it. The page
/// reflows to one column on a phone. A small inline script reports in `#status` how many
/// images loaded (and sets `data-loaded` / `data-errors` on `<body>` for tests).
pub fn index_html(entries: &[GalleryEntry]) -> String {
    index_html_with_live(entries, None, &[])
}

/// [`index_html`], each image linked to its live page when `live` is the page of the
/// browser build (relative to the gallery: `web/index.html`, which `scripts/demo` copies
/// there when the web build is present), and a "glTF conformance" section of `pairs` at
/// the end.
pub fn index_html_with_live(
    entries: &[GalleryEntry],
    live: Option<&str>,
    pairs: &[ConformancePair],
) -> String {
    let mut body = String::new();
    for e in entries {
        let file = e
            .image
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let image = format!(
            "<img src=\"{file}\" width=\"{w}\" height=\"{h}\" alt=\"{title}: {desc}\">",
            title = html_escape(&e.title),
            file = html_escape(&file),
            w = e.size.0,
            h = e.size.1,
            desc = html_escape(&e.description),
        );
        let image = match live {
            Some(page) => format!(
                "<a href=\"{page}?scene={name}\" title=\"open it live (WebGPU)\">{image}</a>",
                page = html_escape(page),
                name = html_escape(&e.name),
            ),
            None => image,
        };
        body += &format!(
            "<section id=\"{name}\">\n  <h2>{title}</h2>\n  {image}\n  \
             <div class=\"formula\">{math}</div>\n  <p>{desc}</p>\n  \
             <p class=\"cmd\"><code>mappa render {name} -o {name}.png</code></p>\n</section>\n",
            name = html_escape(&e.name),
            title = html_escape(&e.title),
            math = crate::mathml::formula_to_mathml(&e.formula),
            desc = html_escape(&e.description),
        );
    }
    if !pairs.is_empty() {
        body += "<section id=\"gltf-conformance\">\n  <h2>glTF conformance</h2>\n  \
                 <p>Khronos glTF 2.0 sample models, opened as <code>mappa render model.gltf</code> \
                 opens them (left) beside the reference screenshot another viewer made (right; \
                 physically based, so colours and highlights differ: layouts, orientations, \
                 cut-outs and see-through parts must not).</p>\n";
        let file = |p: &Path| {
            html_escape(
                &p.file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            )
        };
        for p in pairs {
            let warnings: String = p
                .warnings
                .iter()
                .map(|w| format!("<li>{}</li>", html_escape(w)))
                .collect();
            body += &format!(
                "  <h3 id=\"khronos-{name}\">{name}</h3>\n  <p class=\"pair\">\
                 <img src=\"{image}\" width=\"{w}\" height=\"{h}\" alt=\"{name} rendered by mappa\">\
                 <img src=\"{reference}\" alt=\"{name}: the reference screenshot\" class=\"reference\"></p>\n  \
                 {warnings}\n",
                name = html_escape(&p.name),
                image = file(&p.image),
                reference = file(&p.reference),
                w = p.size.0,
                h = p.size.1,
                warnings = if warnings.is_empty() {
                    String::new()
                } else {
                    format!("<ul class=\"warnings\">{warnings}</ul>")
                },
            );
        }
        body += "</section>\n";
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>mappa gallery</title>\n<style>\n\
         body {{ font-family: sans-serif; max-width: 60rem; margin: 1rem auto; padding: 0 1rem; \
         background: #111; color: #ddd; line-height: 1.4; }}\n\
         section {{ margin-bottom: 3rem; }}\n img {{ max-width: 100%; height: auto; border: 1px solid #333; }}\n\
         .pair img {{ width: 48%; margin-right: 1%; vertical-align: top; }}\n .warnings {{ color: #db8; font-size: 0.9rem; }}\n\
         .formula {{ overflow-x: auto; color: #9cf; font-size: 1.1rem; }}\n .formula math {{ margin: 0.3rem 0; }}\n\
         code {{ color: #9cf; word-break: break-all; }}\n .cmd code {{ color: #888; }}\n</style>\n</head>\n<body>\n\
         <h1>mappa gallery</h1>\n<p>Every built-in scene, rendered headless by <code>mappa gallery</code>. \
         Each image shows one technique of the lecture with the formula it implements.</p>\n\
         <p id=\"status\"></p>\n\
         {body}<script>\n\
         var errors = 0;\n\
         window.addEventListener('error', function () {{ errors++; document.body.dataset.errors = errors; }}, true);\n\
         window.addEventListener('load', function () {{\n\
           var imgs = Array.prototype.slice.call(document.images);\n\
           var ok = imgs.filter(function (i) {{ return i.complete && i.naturalWidth > 0; }}).length;\n\
           document.body.dataset.loaded = ok + '/' + imgs.length;\n\
           document.body.dataset.errors = errors;\n\
           document.getElementById('status').textContent = ok === imgs.length ? '' : \
         (imgs.length - ok) + ' of ' + imgs.length + ' images did not load.';\n\
         }});\n</script>\n</body>\n</html>\n"
    )
}

/// Renders every built-in scene into `dir` at `width`×`height` and writes `dir/index.html`.
/// `progress` is called after each scene with (done, total, name).
pub fn write_gallery(
    renderer: &mut Renderer,
    dir: &Path,
    width: u32,
    height: u32,
    progress: impl FnMut(usize, usize, &str),
) -> Result<Vec<GalleryEntry>> {
    write_gallery_with(renderer, dir, (width, height), None, progress).map(|(e, _)| e)
}

/// [`write_gallery`], and with `models` (a folder of glTF sample models: `NAME/NAME.gltf`
/// beside `NAME/reference-screenshot.png` or `.jpg`) a conformance section: each model
/// rendered as `mappa render` opens it, beside its reference.
pub fn write_gallery_with(
    renderer: &mut Renderer,
    dir: &Path,
    (width, height): (u32, u32),
    models: Option<&Path>,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<(Vec<GalleryEntry>, Vec<ConformancePair>)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut entries = Vec::new();
    for (i, builtin) in BUILTIN_SCENES.iter().enumerate() {
        let data = builtin.load()?;
        let (title, description, formula) = (
            data.title.clone(),
            data.description.clone(),
            data.formula.clone(),
        );
        let time = data.preview_time;
        let mut scene = renderer.prepare(data)?;
        let image = renderer.render_image(&mut scene, time, width, height, true)?;
        let path = dir.join(format!("{}.png", builtin.name));
        write_png_atomic(&image, &path)?;
        entries.push(GalleryEntry {
            name: builtin.name.to_string(),
            title,
            description,
            formula,
            image: path,
            size: (width, height),
        });
        progress(i + 1, BUILTIN_SCENES.len(), builtin.name);
    }
    let pairs = match models {
        Some(folder) => conformance_pairs(renderer, dir, folder, (width, height))?,
        None => Vec::new(),
    };
    let live = dir
        .join("web/index.html")
        .is_file()
        .then_some("web/index.html");
    write_atomic(
        &dir.join("index.html"),
        index_html_with_live(&entries, live, &pairs).as_bytes(),
    )?;
    Ok((entries, pairs))
}

/// Renders each model of `folder` into `dir` (`khronos-NAME.png`) and copies its reference
/// screenshot beside it (`khronos-NAME-reference.EXT`).
fn conformance_pairs(
    renderer: &mut Renderer,
    dir: &Path,
    folder: &Path,
    (width, height): (u32, u32),
) -> Result<Vec<ConformancePair>> {
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .map_err(|e| Error::io(folder, e))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut pairs = Vec::new();
    for name in names {
        let model = folder.join(&name).join(format!("{name}.gltf"));
        let Some(reference) = ["png", "jpg"]
            .iter()
            .map(|ext| {
                folder
                    .join(&name)
                    .join(format!("reference-screenshot.{ext}"))
            })
            .find(|p| p.is_file())
        else {
            continue;
        };
        if !model.is_file() {
            continue;
        }
        let data = crate::scene::load_model_file(&model, false, None)?;
        let warnings = data.warnings.clone();
        let mut scene = renderer.prepare(data)?;
        let image = renderer.render_image(&mut scene, 0.0, width, height, true)?;
        let path = dir.join(format!("khronos-{name}.png"));
        write_png_atomic(&image, &path)?;
        let ext = reference
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        let copy = dir.join(format!("khronos-{name}-reference.{ext}"));
        let bytes = std::fs::read(&reference).map_err(|e| Error::io(&reference, e))?;
        write_atomic(&copy, &bytes)?;
        pairs.push(ConformancePair {
            name,
            image: path,
            reference: copy,
            size: (width, height),
            warnings,
        });
    }
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_escapes_text_and_links_each_image() {
        let entries = vec![GalleryEntry {
            name: "basics".into(),
            title: "A <b> & c".into(),
            description: "d".into(),
            formula: "n·l > 0".into(),
            image: PathBuf::from("/x/basics.png"),
            size: (64, 32),
        }];
        let html = index_html(&entries);
        assert!(html.contains("A &lt;b&gt; &amp; c"));
        assert!(html.contains(
            "src=\"basics.png\" width=\"64\" height=\"32\" alt=\"A &lt;b&gt; &amp; c: d\""
        ));
        assert!(html.contains("<math display=\"block\" alttext=\"n·l &gt; 0\">"));
        assert!(html.contains("<meta name=\"viewport\""));
        assert!(!html.contains("<a href"));
        let live = index_html_with_live(&entries, Some("web/index.html"), &[]);
        assert!(live.contains("<a href=\"web/index.html?scene=basics\""));
    }
}
