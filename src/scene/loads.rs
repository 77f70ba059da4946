//! Reading the scene's assets within its budget: textures (files and procedural ones),
//! images decoded once per load, the environment's cube faces, and what meshes are
//! charged.

use super::*;

/// What a procedural texture may be built from.
pub(super) struct TextureSources<'a> {
    pub(super) environment: Option<&'a EnvironmentData>,
    pub(super) names: &'a [String],
    pub(super) built: &'a [TextureData],
    /// Every texture made from another one: its name and the name it reads.
    pub(super) derived_from: &'a BTreeMap<&'a str, &'a str>,
}

impl TextureSources<'_> {
    pub(super) fn image(&self, name: &str) -> Option<&Image> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.built[i].image)
    }
}

pub(super) fn build_texture(
    name: &str,
    t: &Spanned<TextureDesc>,
    loc: &Locator,
    loads: &mut Loads,
    sources: &TextureSources,
) -> Result<TextureData> {
    let d = t.get_ref();
    let sampler = SamplerOptions {
        filter: d.filter,
        wrap: d.wrap,
        wrap_v: d.wrap_v,
        minify: (d.min_filter.is_some() || d.mip_filter.is_some()).then(|| {
            (
                d.min_filter.unwrap_or(d.filter),
                d.mip_filter.unwrap_or(d.filter),
            )
        }),
        mipmaps: d.mipmaps,
        anisotropy: *d.anisotropy.get_ref(),
    };
    sampler
        .validate()
        .map_err(|m| loc.error(d.anisotropy.span(), format!("textures.{name}: {m}")))?;
    let color_space = match d.color_space {
        ColorSpaceDesc::Srgb => ColorSpace::Srgb,
        ColorSpaceDesc::Linear => ColorSpace::Linear,
    };
    let image = match (&d.path, &d.procedural) {
        (Some(path), None) => read_image(
            loads,
            loc,
            path.span(),
            &format!("textures.{name}.path"),
            path.get_ref(),
            color_space,
            ImageUse::Texture,
        )?,
        (None, Some(p)) => {
            let image = build_procedural(name, p, loc, sources)?;
            // Procedural sides are at most MAX_PROCEDURAL_SIDE: charged once built, the
            // budget is passed by at most one such texture.
            loads
                .charge_texture(&format!("textures.{name}.procedural"), &image)
                .map_err(|m| loc.error(p.span(), m))?;
            image
        }
        _ => {
            return Err(loc.error(
                t.span(),
                format!("textures.{name}: expected exactly one of `path` and `procedural`"),
            ));
        }
    };
    Ok(TextureData {
        name: name.to_string(),
        image,
        sampler,
    })
}

pub(super) fn build_procedural(
    name: &str,
    p: &Spanned<ProceduralDesc>,
    loc: &Locator,
    sources: &TextureSources,
) -> Result<Image> {
    let source = |height: &str| {
        sources.image(height).ok_or_else(|| {
            let field = format!("textures.{name}.procedural.height");
            let message = if sources.derived_from.contains_key(height) {
                // Follow the chain of derived textures from here: a cycle comes back to a
                // name already seen, otherwise it ends at a texture made from another.
                let mut chain = vec![name, height];
                while let Some(&next) = sources.derived_from.get(chain[chain.len() - 1]) {
                    let seen = chain.contains(&next);
                    chain.push(next);
                    if seen {
                        break;
                    }
                }
                let shown = chain
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(" -> ");
                let last = chain[chain.len() - 1];
                if chain[..chain.len() - 1].contains(&last) {
                    format!("{field}: the textures form a cycle ({shown}); expected a texture loaded from a file or a plain procedural kind")
                } else {
                    format!("{field}: {height:?} is itself made from another texture ({shown}); expected a texture loaded from a file or a plain procedural kind")
                }
            } else {
                format!(
                    "{field}: no plain texture named {height:?}; defined: {}",
                    list(sources.names)
                )
            };
            loc.error(p.span(), message)
        })
    };
    let size = match *p.get_ref() {
        ProceduralDesc::Checker { size, .. }
        | ProceduralDesc::Bricks { size, .. }
        | ProceduralDesc::BricksHeight { size, .. }
        | ProceduralDesc::FbmHeight { size, .. }
        | ProceduralDesc::Environment { size, .. }
        | ProceduralDesc::Tree { size, .. }
        | ProceduralDesc::Grass { size, .. }
        | ProceduralDesc::SoftDisc { size }
        | ProceduralDesc::Noise { size, .. } => size,
        ProceduralDesc::NormalFromHeight { ref height, .. }
        | ProceduralDesc::SphereObjectNormals { ref height, .. }
        | ProceduralDesc::SplatControl { ref height, .. } => source(height)?.width,
    };
    if !(1..=MAX_PROCEDURAL_SIDE).contains(&size) {
        return Err(loc.error(
            p.span(),
            format!(
                "textures.{name}.procedural.size: expected 1..={MAX_PROCEDURAL_SIDE}, got {size}"
            ),
        ));
    }
    Ok(match *p.get_ref() {
        ProceduralDesc::Checker { size, cells, a, b } => procedural::checker(size, cells, a, b),
        ProceduralDesc::Bricks {
            size,
            rows,
            brick,
            mortar,
            mortar_width,
        } => procedural::bricks(size, rows.min(size), brick, mortar, mortar_width),
        ProceduralDesc::Noise {
            size,
            cells,
            seed,
            a,
            b,
        } => procedural::noise(size, cells.clamp(1, size), seed, a, b),
        ProceduralDesc::Tree { size, seed } => procedural::tree(size, seed),
        ProceduralDesc::Grass { size, blades, seed } => procedural::grass(size, blades, seed),
        ProceduralDesc::SoftDisc { size } => procedural::soft_disc(size),
        ProceduralDesc::BricksHeight {
            size,
            rows,
            mortar_width,
        } => procedural::bricks_height(size, rows.min(size), mortar_width),
        ProceduralDesc::FbmHeight {
            size,
            cells,
            octaves,
            seed,
        } => procedural::fbm_height(size, cells.clamp(1, size), octaves.clamp(1, 12), seed),
        ProceduralDesc::NormalFromHeight {
            ref height,
            strength,
        } => crate::techniques::normal_map::bake_normal_map(source(height)?, strength),
        ProceduralDesc::SphereObjectNormals {
            ref height,
            strength,
        } => crate::techniques::normal_map::sphere_object_space_map(source(height)?, strength),
        ProceduralDesc::SplatControl {
            ref height,
            extent,
            height_scale,
        } => crate::techniques::splatting::control_from_terrain(
            source(height)?,
            extent,
            height_scale,
        ),
        ProceduralDesc::Environment { size, layout } => {
            let env = sources.environment.ok_or_else(|| {
                loc.error(
                    p.span(),
                    format!("textures.{name}.procedural: kind \"environment\" needs an [environment] table"),
                )
            })?;
            let layout = match layout {
                SphereLayoutDesc::Sphere => SphereLayout::Lecture,
                SphereLayoutDesc::Matcap => SphereLayout::Matcap,
            };
            sphere_map_from_cube(&env.cube, size, layout)
        }
    })
}

/// What a decoded image becomes, for its charge to the budget.
#[derive(Clone, Copy)]
pub(super) enum ImageUse {
    /// A texture or a cube face: a CPU and a GPU copy with mips.
    Texture,
    /// A source converted into something else (an equirect image made into cube faces,
    /// which are charged on their own): the decoded image and the decoder's output.
    Source,
}

/// The scene's folder, its budget and the images decoded so far, for one load.
pub(super) struct Loads<'a> {
    pub(super) root: &'a AssetRoot,
    pub(super) budget: Budget,
    pub(super) images: ImageCache,
    /// Triangles of the meshes charged so far.
    pub(super) triangles: u64,
}

/// Reads and decodes the image `rel`, errors placed at `span` under `field`. Its header is
/// read first and its decoded size charged to the budget, so an image the scene cannot hold
/// is refused before a texel is decoded; a file decoded earlier in this load is shared.
pub(super) fn read_image(
    loads: &mut Loads,
    loc: &Locator,
    span: Range<usize>,
    field: &str,
    rel: &str,
    color_space: ColorSpace,
    usage: ImageUse,
) -> Result<Image> {
    let root = loads.root;
    let at = |m: String| loc.error(span.clone(), m);
    let real = root.resolve(rel).map_err(|m| at(format!("{field}: {m}")))?;
    let charge = |header_bytes: u64| match usage {
        ImageUse::Texture => budget::texture_bytes(header_bytes),
        // While it is converted, the decoder's own (three-channel) output stands beside the
        // RGBA image: up to 3/4 more.
        ImageUse::Source => header_bytes + header_bytes * 3 / 4,
    };
    if let Some(image) = loads.images.get(&real, color_space) {
        let image = image.clone();
        loads
            .budget
            .charge(field, charge(image.byte_len()))
            .map_err(at)?;
        return Ok(image);
    }
    let bytes = root
        .read_resolved(rel, &real)
        .map_err(|e| at(format!("{field}: cannot read image: {e}")))?;
    let name = root.display_path(rel);
    let header =
        Image::read_header(&bytes, &name, color_space).map_err(|e| at(format!("{field}: {e}")))?;
    let decoded = header.decoded_bytes();
    if decoded > loads.budget.remaining() {
        return Err(at(format!(
            "{field}: {}",
            header.over_limit(loads.budget.remaining())
        )));
    }
    loads.budget.charge(field, charge(decoded)).map_err(|m| {
        at(format!(
            "{m}; the {:?} image is {}x{}, {} once decoded",
            header.format,
            header.width,
            header.height,
            budget::size_text(decoded)
        ))
    })?;
    // The decoder's own buffers: the decoded image and its rows, never what the header
    // does not declare.
    let image = Image::decode_within(&bytes, &name, color_space, decoded + (16 << 20))
        .map_err(|e| at(format!("{field}: {e}")))?;
    loads.images.insert(real, color_space, image.clone());
    Ok(image)
}

pub(super) fn build_environment(
    e: &EnvironmentDesc,
    loc: &Locator,
    loads: &mut Loads,
) -> Result<EnvironmentData> {
    let span = e.source.span();
    let source = match e.source.get_ref() {
        EnvSourceDesc::Sky {
            size,
            zenith,
            horizon,
            ground,
            sun_direction,
            sun_color,
            sun_size,
            clouds,
            seed,
        } => {
            if Vec3::from(*sun_direction).length() < 1e-6 {
                return Err(loc.error(
                    span,
                    "environment.source.sun_direction: expected a non-zero vector",
                ));
            }
            let sky = ProceduralSky {
                zenith: Vec3::from(*zenith),
                horizon: Vec3::from(*horizon),
                ground: Vec3::from(*ground),
                sun_direction: Vec3::from(*sun_direction),
                sun_color: Vec3::from(*sun_color),
                sun_size_deg: *sun_size,
                clouds: clouds.clamp(0.0, 1.0),
                seed: *seed,
            };
            // Six faces, float ones for an HDR sky, charged before they are evaluated.
            let texel = if sky.is_hdr() { 16 } else { 4 };
            let faces = 6 * u64::from(*size) * u64::from(*size) * texel;
            loads
                .budget
                .charge("environment.source", super::budget::texture_bytes(faces))
                .map_err(|m| loc.error(span.clone(), m))?;
            CubeSource::Sky {
                sky,
                face_size: *size,
            }
        }
        EnvSourceDesc::Faces { paths } => {
            // The count is checked before any face is read: 100 paths are not decoded.
            if paths.len() != 6 {
                return Err(loc.error(
                    span,
                    format!(
                        "environment.source.paths: expected 6 images (+x, -x, +y, -y, +z, -z), \
                         found {}",
                        paths.len()
                    ),
                ));
            }
            let mut images = Vec::new();
            for (i, p) in paths.iter().enumerate() {
                let field = format!("environment.source.paths[{i}]");
                images.push(read_image(
                    loads,
                    loc,
                    span.clone(),
                    &field,
                    p,
                    ColorSpace::Srgb,
                    ImageUse::Texture,
                )?);
            }
            let faces: [Image; 6] = images.try_into().map_err(|_| {
                loc.error(span.clone(), "environment.source.paths: expected 6 images")
            })?;
            CubeSource::Faces(Box::new(faces))
        }
        EnvSourceDesc::Cross { path } => CubeSource::Cross(read_image(
            loads,
            loc,
            span.clone(),
            "environment.source.path",
            path,
            ColorSpace::Srgb,
            ImageUse::Texture,
        )?),
        EnvSourceDesc::Equirect { path, size } => {
            let field = "environment.source.path";
            let image = read_image(
                loads,
                loc,
                span.clone(),
                field,
                path,
                ColorSpace::Srgb,
                ImageUse::Source,
            )?;
            let texel = if matches!(image.pixels, crate::assets::Pixels::RgbaF32(_)) {
                16
            } else {
                4
            };
            loads
                .budget
                .charge(
                    "environment.source.size",
                    budget::texture_bytes(6 * u64::from(*size).pow(2) * texel),
                )
                .map_err(|m| loc.error(span.clone(), m))?;
            CubeSource::Equirect {
                image,
                face_size: *size,
            }
        }
    };
    let cube = source
        .build()
        .map_err(|m| loc.error(span, format!("environment.source: {m}")))?;
    // Turned once here, so the skybox, reflections and the light around all agree.
    let cube = if e.rotation.rem_euclid(360.0) == 0.0 {
        cube
    } else {
        cube.rotated_about_y(e.rotation)
    };
    Ok(EnvironmentData {
        cube,
        skybox: e.skybox,
        lighting: e.lighting,
        intensity: e.intensity,
    })
}

impl Loads<'_> {
    /// Charges a mesh's memory to the budget and its triangles to the scene's triangle
    /// limit ([`MAX_SCENE_TRIANGLES`]), the work every frame draws.
    pub(super) fn charge_mesh(
        &mut self,
        field: &str,
        size: MeshSize,
    ) -> std::result::Result<(), String> {
        let triangles = self.triangles + size.triangles();
        if triangles > MAX_SCENE_TRIANGLES {
            let so_far = if self.triangles > 0 {
                format!(" ({triangles} with the meshes before it)")
            } else {
                String::new()
            };
            return Err(format!(
                "{field}: {} triangles{so_far}; mappa draws at most {MAX_SCENE_TRIANGLES} \
                 triangles a frame (lower the mesh's segments, rings, sides or subdivisions, \
                 or use a smaller file)",
                size.triangles()
            ));
        }
        self.budget
            .charge(field, budget::mesh_bytes(size.vertices, size.indices))?;
        self.triangles = triangles;
        Ok(())
    }

    /// Charges a mesh file's part: its mesh's memory once, with its instances' transforms,
    /// and its triangles once per instance (each is drawn every frame).
    pub(super) fn charge_part(
        &mut self,
        field: &str,
        part: &crate::assets::ModelPart,
    ) -> std::result::Result<(), String> {
        let size = MeshSize::of(&part.mesh);
        let drawn = MeshSize {
            vertices: size.vertices,
            indices: size.indices.saturating_mul(part.draws()),
        };
        let triangles = self.triangles.saturating_add(drawn.triangles());
        if triangles > MAX_SCENE_TRIANGLES {
            return Err(format!(
                "{field}: {} triangles drawn ({} instances of {}){}; mappa draws at most \
                 {MAX_SCENE_TRIANGLES} triangles a frame (use a smaller file)",
                drawn.triangles(),
                part.draws(),
                size.triangles(),
                if self.triangles > 0 {
                    format!(" ({triangles} with the meshes before it)")
                } else {
                    String::new()
                }
            ));
        }
        self.budget
            .charge(field, budget::mesh_bytes(size.vertices, size.indices))?;
        self.budget.charge(
            &format!("{field} instances"),
            part.instances.len() as u64 * super::BYTES_PER_OBJECT,
        )?;
        self.triangles = triangles;
        Ok(())
    }

    /// Charges a decoded texture (its CPU and GPU copies with mips) to the budget.
    pub(super) fn charge_texture(
        &mut self,
        field: &str,
        image: &Image,
    ) -> std::result::Result<(), String> {
        self.budget
            .charge(field, budget::texture_bytes(image.byte_len()))
    }

    /// What a mesh file may still make: the triangles left under [`MAX_SCENE_TRIANGLES`]
    /// and the bytes left in the budget.
    pub(super) fn limits(&self) -> LoadLimits {
        let indices = 3 * (MAX_SCENE_TRIANGLES - self.triangles);
        LoadLimits {
            vertices: indices.min(self.budget.remaining() / 96),
            indices,
            image_bytes: self.budget.remaining(),
        }
    }
}

/// The scene's textures and their names, in file order, except that textures derived from
/// other textures (normal maps baked from heights, splat control maps) are built after the
/// plain ones they read.
pub(super) fn build_textures(
    textures: &BTreeMap<String, Spanned<TextureDesc>>,
    environment: Option<&EnvironmentData>,
    loc: &Locator,
    loads: &mut Loads,
) -> Result<(Vec<String>, Vec<TextureData>)> {
    let derived_from: BTreeMap<&str, &str> = textures
        .iter()
        .filter_map(
            |(name, t)| match t.get_ref().procedural.as_ref()?.get_ref() {
                ProceduralDesc::NormalFromHeight { height, .. }
                | ProceduralDesc::SphereObjectNormals { height, .. }
                | ProceduralDesc::SplatControl { height, .. } => {
                    Some((name.as_str(), height.as_str()))
                }
                _ => None,
            },
        )
        .collect();
    let mut texture_names = Vec::new();
    let mut texture_data: Vec<TextureData> = Vec::new();
    for pass in [false, true] {
        for (name, t) in textures
            .iter()
            .filter(|(name, _)| derived_from.contains_key(name.as_str()) == pass)
        {
            let sources = TextureSources {
                environment,
                names: &texture_names,
                built: &texture_data,
                derived_from: &derived_from,
            };
            let built = build_texture(name, t, loc, loads, &sources)?;
            texture_data.push(built);
            texture_names.push(name.clone());
        }
    }
    Ok((texture_names, texture_data))
}
