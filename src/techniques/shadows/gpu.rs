//! The GPU side of shadow maps: one depth texture array holding every map of every light
//! that casts (a directional light's cascades, a spot light's map, a point light's six
//! faces), the uniform the lookup reads (`shadows.wgsl`), the frame uniform of each map's
//! view, and the decision of which maps are drawn again this frame. [`ShadowLighting`] is
//! the lighting input (`frame::lighting`) through which the render core binds them and
//! draws the maps due.

use glam::{Mat4, Vec3};

use super::{ShadowSettings, ShadowView, layers_of, light_views};
use crate::error::Result;
use crate::frame::lighting::{DepthJob, LightingInput, LightingScene, light_code};
use crate::frame::{FrameContext, FrameUniform, SceneView};
use crate::gpu::GpuContext;
use crate::math::{Light, bounds_of, bounds_under};
use crate::scene::MAX_LIGHTS;
use crate::scene::SceneData;

/// One light as `shadows.wgsl` reads it (`ShadowLight`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ShadowLightUniform {
    /// World → light clip space of each map.
    pub view_proj: [[[f32; 4]; 4]; 6],
    /// x the first layer of the map array, y layers (cascades), z the cascades' blend
    /// band; w unused (the kind and the filter are the pipeline's `SHADOW_LIGHTS`).
    pub info: [f32; 4],
    /// x bias (world), y normal offset (texels), z radius (texels), w PCSS light size.
    pub bias: [f32; 4],
    /// World units per unit of stored depth, per map (x for spot and point lights).
    pub depth_range: [f32; 4],
    /// World size of a texel, per map (x: at unit distance for spot and point lights).
    pub texel: [f32; 4],
    /// xyz the light's position; w the map's side over the array's side.
    pub eye: [f32; 4],
}

/// Every light's shadows (`Shadows` in `shadows.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ShadowUniform {
    /// One entry per scene light (kind 0: casts none).
    pub lights: [ShadowLightUniform; MAX_LIGHTS],
    /// x the array's side in texels, y its inverse.
    pub atlas: [f32; 4],
}

/// The maps of one casting light.
struct LightMaps {
    light: usize,
    /// Its kind's code (1 directional, 2 spot, 3 point).
    kind: u32,
    settings: ShadowSettings,
    first: u32,
    layers: u32,
    /// What its maps were last drawn for (views and casters), so a still scene draws
    /// them once.
    drawn_for: Option<Vec<u32>>,
}

/// Shadow maps, their uniform and the bind group lit surfaces read them through (group 3).
pub struct GpuShadows {
    /// The map array as the lookups read it, and their comparison sampler.
    array: wgpu::TextureView,
    compare: wgpu::Sampler,
    uniform: wgpu::Buffer,
    layer_views: Vec<wgpu::TextureView>,
    views: Vec<SceneView>,
    lights: Vec<LightMaps>,
    side: u32,
    /// Each object's mesh bounds in its own coordinates (instances included).
    object_bounds: Vec<(Vec3, Vec3)>,
    /// The bounds of every billboard and impostor card, `None` without any.
    card_bounds: Option<(Vec3, Vec3)>,
    /// The layers the last [`GpuShadows::schedule`] found due.
    due: Vec<usize>,
    /// Maps drawn so far (the reuse test's count).
    pub maps_drawn: u64,
}

/// The shadow maps' entries of group 3 (bindings 0–2): the uniform, and the map array
/// with its comparison sampler.
pub fn lighting_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    use crate::gpu::layout::{layout_entry, uniform_buffer};
    let fragment = wgpu::ShaderStages::FRAGMENT;
    vec![
        layout_entry(0, fragment, uniform_buffer(false)),
        layout_entry(
            1,
            fragment,
            wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Depth,
                view_dimension: wgpu::TextureViewDimension::D2Array,
                multisampled: false,
            },
        ),
        layout_entry(
            2,
            fragment,
            wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
        ),
    ]
}

/// The bytes the maps of `data`'s lights take (one array, the largest resolution's side).
pub fn shadow_map_bytes(data: &SceneData) -> u64 {
    let (side, layers) = array_size(data);
    if layers == 0 {
        return 0;
    }
    u64::from(side).pow(2) * u64::from(layers) * 4
}

/// The array's side and layer count for `data`'s casting lights (0 layers when none casts),
/// the count padded so that wgpu's GL backend makes an array of it
/// ([`crate::gpu::array_layers_for_gl`]: one spot light's one map, one point light's six).
fn array_size(data: &SceneData) -> (u32, u32) {
    let mut side = 0;
    let mut layers = 0;
    for (light, s) in data.lights.iter().zip(&data.light_shadows) {
        if let Some(s) = s {
            side = side.max(s.resolution);
            layers += layers_of(light, s);
        }
    }
    let layers = if layers == 0 {
        0
    } else {
        crate::gpu::array_layers_for_gl(layers)
    };
    (side, layers)
}

/// A light's kind as `SHADOW_LIGHTS` codes it.
fn kind_code(light: &Light) -> u32 {
    match light {
        Light::Directional { .. } => 1,
        Light::Spot { .. } => 2,
        Light::Point { .. } => 3,
    }
}

impl GpuShadows {
    /// The maps of `data`'s casting lights (a 1×1 stand-in array when none casts).
    pub fn new(gpu: &GpuContext, frame: &wgpu::BindGroupLayout, data: &SceneData) -> Result<Self> {
        let (side, layers) = array_size(data);
        // The stand-in of a scene without shadows: 1×1, two layers (see `array_size`).
        let (side, layers) = (side.max(1), crate::gpu::array_layers_for_gl(layers));
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow maps"),
            size: wgpu::Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: crate::gpu::DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let array = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("shadow map array"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });

        let layer_views: Vec<wgpu::TextureView> = (0..layers)
            .map(|l| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some(&format!("shadow map layer {l}")),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: l,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let views = (0..layers)
            .map(|l| SceneView::new(gpu, frame, &format!("shadow map {l}")))
            .collect();
        let comparison = |label: &str, filter| {
            gpu.device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                mag_filter: filter,
                min_filter: filter,
                compare: Some(wgpu::CompareFunction::LessEqual),
                ..Default::default()
            })
        };
        let compare = comparison("shadow comparison (bilinear)", wgpu::FilterMode::Linear);

        let uniform = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadow uniform"),
            size: std::mem::size_of::<ShadowUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut lights = Vec::new();
        let mut first = 0;
        for (i, (light, s)) in data.lights.iter().zip(&data.light_shadows).enumerate() {
            if let Some(s) = s {
                let layers = layers_of(light, s);
                lights.push(LightMaps {
                    light: i,
                    kind: kind_code(light),
                    settings: *s,
                    first,
                    layers,
                    drawn_for: None,
                });
                first += layers;
            }
        }
        let object_bounds = data
            .objects
            .iter()
            .map(|o| {
                let (lo, hi) = data
                    .meshes
                    .get(o.mesh)
                    .map_or((Vec3::ZERO, Vec3::ZERO), |m| m.bounds());
                if o.instances.is_empty() {
                    return (lo, hi);
                }
                bounds_under(lo, hi, o.instances.iter().copied())
            })
            .collect();
        // Cards reach a card's diagonal from their centres (impostors: their model's).
        let radius_of = |object: usize| {
            data.objects
                .get(object)
                .and_then(|o| data.meshes.get(o.mesh).map(|m| (m, o.scale.max_element())))
                .map_or(1.0, |(m, scale)| {
                    let (lo, hi) = m.bounds();
                    (hi - lo).length() * scale.abs()
                })
        };
        let cards = data
            .billboards
            .iter()
            .filter(|g| g.cast_shadows)
            .flat_map(|g| g.centres.iter().map(move |c| (*c, g.size.length() * 1.5)))
            .chain(
                data.impostors
                    .iter()
                    .filter(|g| data.objects.get(g.object).is_some_and(|o| o.cast_shadows))
                    .flat_map(|g| {
                        let r = radius_of(g.object);
                        g.centres.iter().map(move |c| (*c, r))
                    }),
            )
            .flat_map(|(c, r)| [c - Vec3::splat(r), c + Vec3::splat(r)]);
        let card_bounds = Some(bounds_of(cards)).filter(|(lo, hi)| lo.x <= hi.x);
        let shadows = GpuShadows {
            array,
            compare,
            uniform,
            layer_views,
            views,
            lights,
            side,
            object_bounds,
            card_bounds,
            due: Vec::new(),
            maps_drawn: 0,
        };
        gpu.queue.write_buffer(
            &shadows.uniform,
            0,
            bytemuck::bytes_of(&ShadowUniform {
                lights: [ShadowLightUniform::default(); MAX_LIGHTS],
                atlas: [side as f32, 1.0 / side as f32, 0.0, 0.0],
            }),
        );
        Ok(shadows)
    }

    /// Its entries in group 3 ([`lighting_entries`]' bindings 0–2).
    pub fn entries(&self) -> [wgpu::BindGroupEntry<'_>; 3] {
        [
            wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&self.array),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&self.compare),
            },
        ]
    }

    /// The surface pipelines' lighting code (`frame::lighting::light_code`): each casting
    /// light's kind (1 directional, 2 spot, 3 point) and filter
    /// ([`super::ShadowFilter::code`]). Pipelines are specialised by it, so a light without
    /// shadows costs nothing and each light compiles only its filter.
    pub fn pipeline_code(&self) -> u32 {
        self.lights
            .iter()
            .filter(|m| m.light < MAX_LIGHTS)
            .map(|m| light_code(m.light, m.kind, m.settings.filter.code()))
            .fold(0, |a, b| a | b)
    }

    /// The world bounds of every drawn object at this frame (what the maps must reach).
    fn scene_bounds(&self, data: &SceneData, models: &[Mat4]) -> (Vec3, Vec3) {
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for ((o, (a, b)), m) in data.objects.iter().zip(&self.object_bounds).zip(models) {
            if o.visible {
                let (p, q) = bounds_under(*a, *b, [*m]);
                lo = lo.min(p);
                hi = hi.max(q);
            }
        }
        if let Some((a, b)) = self.card_bounds {
            lo = lo.min(a);
            hi = hi.max(b);
        }
        if lo.x > hi.x {
            (Vec3::splat(-1.0), Vec3::ONE)
        } else {
            (lo, hi)
        }
    }

    /// This frame's maps: fitted to the frame's camera and lights, the uniform written, and
    /// the maps whose views or casters changed since they were drawn kept as due (every map
    /// of a light is drawn again together; [`GpuShadows::jobs`]).
    pub fn schedule(&mut self, gpu: &GpuContext, ctx: &FrameContext, data: &SceneData) {
        self.due.clear();
        if self.lights.is_empty() {
            return;
        }
        let bounds = self.scene_bounds(data, &ctx.models);
        let aspect = ctx.size.0 as f32 / ctx.size.1.max(1) as f32;
        let casters: Vec<u32> = data
            .objects
            .iter()
            .zip(&ctx.models)
            .filter(|(o, _)| o.cast_shadows && o.visible)
            .flat_map(|(_, m)| m.to_cols_array())
            .map(f32::to_bits)
            .collect();
        let mut uniform = ShadowUniform {
            lights: [ShadowLightUniform::default(); MAX_LIGHTS],
            atlas: [self.side as f32, 1.0 / self.side as f32, 0.0, 0.0],
        };
        let mut due = Vec::new();
        for maps in &mut self.lights {
            let Some(light) = ctx.lights.get(maps.light) else {
                continue;
            };
            let s = maps.settings;
            let views = light_views(light, &s, &ctx.camera, aspect, bounds);
            let u = &mut uniform.lights[maps.light];
            for (k, v) in views.iter().enumerate().take(6) {
                u.view_proj[k] = v.view_proj.to_cols_array_2d();
                if k < 4 {
                    u.depth_range[k] = v.depth_range;
                    u.texel[k] = v.texel;
                }
            }
            let perspective = views.first().filter(|v| v.perspective);
            // A perspective map's far and near distances (`perspective_depth`).
            if let Some(v) = perspective {
                u.depth_range = [v.depth_range, v.near, 0.0, 0.0];
            }
            u.info = [
                maps.first as f32,
                maps.layers as f32,
                s.blend,
                f32::from(u8::from(perspective.is_some())),
            ];
            u.bias = [s.bias, s.normal_bias, s.radius, s.light_size];
            let eye = views.first().map_or(Vec3::ZERO, |v| v.eye);
            u.eye = eye.extend(s.resolution as f32 / self.side as f32).into();
            let mut key: Vec<u32> = views
                .iter()
                .flat_map(|v| v.view_proj.to_cols_array())
                .map(f32::to_bits)
                .collect();
            key.extend(&casters);
            // The cards' captures and which instances are cards (`FrameContext::card_generation`).
            key.extend([
                ctx.card_generation as u32,
                (ctx.card_generation >> 32) as u32,
            ]);
            if maps.drawn_for.as_ref() == Some(&key) {
                continue;
            }
            maps.drawn_for = Some(key);
            for (k, v) in views.iter().enumerate() {
                let layer = maps.first as usize + k;
                self.views[layer].write(gpu, &map_frame(v, &s));
                due.push(layer);
            }
        }
        gpu.queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
        self.maps_drawn += due.len() as u64;
        self.due = due;
    }

    /// The passes of the maps the last [`GpuShadows::schedule`] found due.
    pub fn jobs(&self) -> Vec<DepthJob<'_>> {
        self.due
            .iter()
            .map(|&layer| {
                let maps = self
                    .lights
                    .iter()
                    .find(|m| (m.first..m.first + m.layers).contains(&(layer as u32)));
                DepthJob {
                    label: format!("shadow map {layer}"),
                    depth: &self.layer_views[layer],
                    frame_group: &self.views[layer].group,
                    size: maps.map_or(self.side, |m| m.settings.resolution),
                    slope_bias: maps.map_or(ShadowSettings::default().slope_bias, |m| {
                        m.settings.slope_bias
                    }),
                }
            })
            .collect()
    }
}

/// Shadow maps as a lighting input: group 3's bindings 0–2 ([`lighting_entries`]), the
/// lighting code of the casting lights, and the maps due each frame as depth views of the
/// casters. Its part is the scene's [`GpuShadows`].
pub struct ShadowLighting;

impl LightingInput for ShadowLighting {
    type Part = GpuShadows;

    fn id(&self) -> &'static str {
        "shadows"
    }

    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        lighting_entries()
    }

    fn upload(&self, scene: &LightingScene) -> Result<GpuShadows> {
        GpuShadows::new(scene.gpu, scene.frame_layout, scene.data)
    }

    fn entries<'a>(&'a self, part: &'a GpuShadows) -> Vec<wgpu::BindGroupEntry<'a>> {
        part.entries().to_vec()
    }

    fn lighting_code(&self, part: &GpuShadows) -> u32 {
        part.pipeline_code()
    }

    fn schedule(
        &self,
        gpu: &GpuContext,
        part: &mut GpuShadows,
        ctx: &FrameContext,
        data: &SceneData,
    ) {
        part.schedule(gpu, ctx, data);
    }

    fn depth_jobs<'a>(&self, part: &'a GpuShadows) -> Vec<DepthJob<'a>> {
        part.jobs()
    }
}

/// The frame uniform of one map's view: its matrices, viewport.z the slope-scaled bias. A
/// directional light's eye (which only billboards read, to face it) is far towards the
/// light.
fn map_frame(v: &ShadowView, s: &ShadowSettings) -> FrameUniform {
    let to_world = v.view.inverse();
    let eye = if v.perspective {
        v.eye
    } else {
        to_world.transform_point3(Vec3::Z * 1.0e4)
    };
    let projection = v.view_proj * to_world;
    let mut f = FrameUniform::from_matrices(eye, v.view, projection, Vec3::ZERO, &[]);
    // Exactly the matrix the lookup compares with.
    f.view_proj = v.view_proj.to_cols_array_2d();
    f.viewport = [s.resolution as f32, s.resolution as f32, s.slope_bias, 0.0];
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaders::layout;

    #[test]
    fn the_uniforms_and_the_disc_are_the_shaders() {
        layout::assert_sizes(
            "lit",
            &[
                ("ShadowLight", std::mem::size_of::<ShadowLightUniform>()),
                ("Shadows", std::mem::size_of::<ShadowUniform>()),
            ],
        );
        assert_eq!(
            layout::vec2_array("lit", "POISSON_DISC"),
            super::super::POISSON_DISC.to_vec()
        );
    }
}
