//! Shadow maps (techniques.md §12), the lecture's first example of a texture emulating a
//! non-local effect (slide 2): whether a point sees a light is a question about the whole
//! scene, answered with one texture per light. The scene is drawn once from the light into
//! a depth texture, the **shadow map**, which stores for every direction from the light
//! the depth of the nearest surface. A point `p` is lit when nothing stored is nearer:
//!
//! `lit = z_light(p′) − bias ≤ depth_map(proj_light(p′))`,  `p′ = p + n · normal_bias · texel(p)`
//!
//! where `z_light` is the light's depth of a point, the depth its projection rasterises (the
//! orthographic depth of a directional light's box, linear; for spot and point lights the
//! perspective depth `z = f/(f − n)·(1 − n/w)` of the view depth `w`, [`ShadowView::depth_at`]),
//! `proj_light` its texel in the map, `n` the surface's geometric normal and `texel(p)` the
//! world size of one shadow-map texel at `p`. `bias` is in world units: the lookup turns it
//! into depth units at the receiver ([`ShadowView::range_at`], `dw/dz` of a perspective
//! map), so it means the same distance everywhere. The map itself stores each caster's
//! depth plus a slope-scaled term, `z + slope_bias · max(|∂z/∂x|, |∂z/∂y|)` (per shadow-map
//! texel), so a surface does not shadow itself where it is tilted away from the light. For
//! the casters that cut nothing the rasteriser adds that term
//! (`wgpu::DepthBiasState::slope_scale`, with no fragment stage, so a software rasteriser
//! keeps its early depth test); alpha-tested, blended and card casters add it in their
//! fragment stage (`shadow_caster_depth`). `tests/shadows.rs` holds the two to the same
//! acne.
//!
//! The artefacts a student should learn to see: **acne** (a lit surface striped by its own
//! shadow, because one texel's stored depth is compared with the many depths of the
//! surface it covers: too little `bias`, `slope_bias` or `normal_bias`), **peter-panning**
//! (a shadow detached from its caster: too much), and **aliasing** (square steps along a
//! shadow's edge where one texel covers many pixels: too low a `resolution`, or a cascade
//! too wide; see the shadow-texels debug view).
//!
//! - **Directional lights** use an orthographic map per **cascade**: the view frustum is
//!   split along its depth ([`cascade_splits`], the practical scheme blending uniform and
//!   logarithmic splits), each slice's bounding sphere gets its own map, so near the eye a
//!   texel is small. The sphere's size does not change when the camera turns and its centre
//!   is moved in whole texels in the light's frame ([`directional_cascade`]), so shadows do
//!   not shimmer as the camera moves. A point is looked up in the first cascade that
//!   contains it with the filter's margin.
//! - **Spot lights** use a perspective map over their cone ([`spot_view`]).
//! - **Point lights** use six 90° maps, one per cube face, with the dynamic cube map's own
//!   face views ([`crate::techniques::dynamic_cube::face_view`]); a point is looked up in
//!   the face of its direction's major axis.
//!
//! Filters: `hard` compares one texel (nearest, the exact test above); `pcf` averages the
//! test over 16 taps of a Poisson disc of `radius` texels ([`POISSON_DISC`]), turned per
//! pixel by interleaved gradient noise so the pattern does not band, each tap compared
//! with bilinear weights by the hardware (a disc rather than an N×N grid: the same number of
//! taps covers a round penumbra without the grid's axis-aligned steps); `pcss` (percentage-
//! closer soft shadows) first finds the mean depth of the blockers in the disc
//! ([`mean_blocker_depth`], from comparisons only), then widens the disc by
//! [`pcss_penumbra`]: contact-hardening shadows, sharp where the caster touches the
//! receiver and soft far from it. The maps are only ever compared, never read, so every
//! backend (wgpu's GL one too) runs every filter.
//!
//! Casters: meshes (displaced ones displaced, alpha-tested and blended ones cut out), and
//! billboards and impostors, which turn to face the light as they face an eye and cast
//! their cut-out shape. Limits: billboards, impostors, sprites and particles receive no
//! shadows, and sprites and particles cast none; a mesh caster's alpha test reads its
//! first UV set; the cascades' blend band is dithered ([`takes_next_cascade`]),
//! not a mix of two lookups; one shadow-map resolution per light. WGSL twin: `shadows.wgsl`
//! (`shadow_visibility`, `shadow_caster_depth`); `tests/shadows.rs` holds the images to a
//! ray caster that intersects the scene's triangles.

pub mod gpu;
pub mod map_view;

use glam::{Mat4, Vec2, Vec3};
use serde::Deserialize;

use crate::math::{Camera, Light, box_corners};
use crate::techniques::dynamic_cube::{face_projection, face_view};
use crate::techniques::environment::CubeFace;

/// Most cascades of a directional light.
pub const MAX_CASCADES: u32 = 4;
/// Smallest and largest shadow-map side, texels.
pub const MIN_RESOLUTION: u32 = 64;
/// Largest shadow-map side, texels.
pub const MAX_RESOLUTION: u32 = 4096;
/// Most PCF / PCSS radius, texels.
pub const MAX_RADIUS: f32 = 16.0;

/// The 16 taps of the PCF and PCSS disc, in the unit disc (a Poisson-disc set: no two
/// closer than 0.38), the first four at its rim towards +x, +y, −x and −y (PCF's early
/// out). WGSL twin: `POISSON_DISC` in `shadows.wgsl` (`tests/wgsl.rs` reads it
/// back).
pub const POISSON_DISC: [[f32; 2]; 16] = [
    [0.922, 0.052],
    [0.282, 0.910],
    [-0.828, -0.042],
    [0.022, -0.935],
    [0.582, -0.172],
    [-0.365, -0.332],
    [-0.752, 0.405],
    [0.842, 0.475],
    [-0.270, 0.152],
    [0.290, 0.197],
    [0.005, -0.542],
    [0.442, -0.580],
    [-0.036, 0.663],
    [-0.739, -0.480],
    [0.062, -0.146],
    [-0.389, -0.862],
];

/// How the shadow test is filtered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShadowFilter {
    /// One texel, nearest: the bare comparison.
    Hard,
    /// Percentage-closer filtering over a rotated Poisson disc of `radius` texels.
    #[default]
    Pcf,
    /// Percentage-closer soft shadows: a blocker search, then PCF as wide as the penumbra
    /// a light of `light_size` casts.
    Pcss,
}

impl ShadowFilter {
    /// Its code in the shader (`shadows.wgsl`).
    pub fn code(self) -> u32 {
        self as u32
    }
}

/// One light's shadows, as the renderer uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowSettings {
    /// Side of each map, texels.
    pub resolution: u32,
    /// Constant bias, world units (subtracted from the receiver's light depth).
    pub bias: f32,
    /// Slope-scaled bias: times the caster's depth change per shadow-map texel.
    pub slope_bias: f32,
    /// Normal offset of the lookup, shadow-map texels.
    pub normal_bias: f32,
    /// The filter.
    pub filter: ShadowFilter,
    /// PCF disc radius, texels (PCSS: the blocker search's radius).
    pub radius: f32,
    /// Cascades of a directional light (1..=[`MAX_CASCADES`]).
    pub cascades: u32,
    /// PCSS: the light's size (world units for spot and point lights; for a directional
    /// light its angular diameter, degrees).
    pub light_size: f32,
    /// How far from the camera a directional light's cascades reach (world units; 0: the
    /// camera's far plane).
    pub distance: f32,
    /// The blend band at a directional cascade's edge, as a share of its map's side
    /// (0..=0.5; 0: none): [`takes_next_cascade`].
    pub blend: f32,
}

impl Default for ShadowSettings {
    fn default() -> Self {
        ShadowSettings {
            resolution: 1024,
            bias: 0.02,
            slope_bias: 1.5,
            normal_bias: 1.0,
            filter: ShadowFilter::Pcf,
            radius: 1.5,
            cascades: 2,
            light_size: 0.3,
            distance: 0.0,
            blend: 0.1,
        }
    }
}

/// `shadows = { ... }` of a light (ranges in `scene::ranges`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadowDesc {
    /// Map side, texels.
    #[serde(default = "defaults::resolution")]
    pub resolution: u32,
    /// Constant bias, world units.
    #[serde(default = "defaults::bias")]
    pub bias: f32,
    /// Slope-scaled bias.
    #[serde(default = "defaults::slope_bias")]
    pub slope_bias: f32,
    /// Normal offset, texels.
    #[serde(default = "defaults::normal_bias")]
    pub normal_bias: f32,
    /// `"hard"`, `"pcf"` or `"pcss"`.
    #[serde(default)]
    pub filter: ShadowFilter,
    /// Filter radius, texels.
    #[serde(default = "defaults::radius")]
    pub radius: f32,
    /// Cascades (directional lights).
    #[serde(default = "defaults::cascades")]
    pub cascades: u32,
    /// PCSS light size.
    #[serde(default = "defaults::light_size")]
    pub light_size: f32,
    /// Cascades' reach (directional lights), 0 = the camera's far plane.
    #[serde(default)]
    pub distance: f32,
    /// The blend band at a cascade's edge, share of its side (directional lights).
    #[serde(default = "defaults::blend")]
    pub blend: f32,
}

mod defaults {
    use super::ShadowSettings;
    pub fn resolution() -> u32 {
        ShadowSettings::default().resolution
    }
    pub fn bias() -> f32 {
        ShadowSettings::default().bias
    }
    pub fn slope_bias() -> f32 {
        ShadowSettings::default().slope_bias
    }
    pub fn normal_bias() -> f32 {
        ShadowSettings::default().normal_bias
    }
    pub fn radius() -> f32 {
        ShadowSettings::default().radius
    }
    pub fn cascades() -> u32 {
        ShadowSettings::default().cascades
    }
    pub fn light_size() -> f32 {
        ShadowSettings::default().light_size
    }
    pub fn blend() -> f32 {
        ShadowSettings::default().blend
    }
}

impl From<ShadowDesc> for ShadowSettings {
    fn from(d: ShadowDesc) -> Self {
        ShadowSettings {
            resolution: d.resolution,
            bias: d.bias,
            slope_bias: d.slope_bias,
            normal_bias: d.normal_bias,
            filter: d.filter,
            radius: d.radius,
            cascades: d.cascades,
            light_size: d.light_size,
            distance: d.distance,
            blend: d.blend,
        }
    }
}

/// One shadow map's viewpoint: the light's view and projection, and how its depth and
/// texels measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowView {
    /// World → light clip space.
    pub view_proj: Mat4,
    /// World → the light's view (billboards turn to face it as they face an eye).
    pub view: Mat4,
    /// The light's position (spot, point); unused for directional cascades.
    pub eye: Vec3,
    /// A perspective view (spot, point): its map stores the projection's depth
    /// `z = f/(f − n)·(1 − n/w)` of a point at view depth `w`, not linear in distance.
    /// Otherwise orthographic (directional), whose depth is linear already.
    pub perspective: bool,
    /// The box's depth range, world units per unit of stored depth (directional), or the
    /// projection's far distance `f` (spot, point).
    pub depth_range: f32,
    /// The projection's near distance `n` (spot, point; 0 for directional views).
    pub near: f32,
    /// World size of one texel: at unit distance from the light (spot, point), or
    /// everywhere (directional).
    pub texel: f32,
}

impl ShadowView {
    /// The depth the map stores for a surface at `p` (before the slope term):
    /// [`shadow_depth`].
    pub fn depth(&self, p: Vec3) -> f32 {
        shadow_depth(self, p)
    }

    /// The map coordinates of `p`: `uv` in 0..1 (v down the image, as textures are
    /// addressed) and whether `p` is in front of the light.
    pub fn uv(&self, p: Vec3) -> (Vec2, bool) {
        let q = self.view_proj * p.extend(1.0);
        let ndc = Vec2::new(q.x, q.y) / q.w;
        (Vec2::new(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5), q.w > 0.0)
    }

    /// The world size of one texel at `p`.
    pub fn texel_at(&self, p: Vec3) -> f32 {
        if self.perspective {
            self.texel * (p - self.eye).length()
        } else {
            self.texel
        }
    }
}

/// The stored depth of a surface at `p` seen from `view`: its projection's depth, the
/// orthographic box's (0 at the light's side, linear) for directional lights, the
/// perspective one ([`ShadowView::depth_at`] of its view depth) for spot and point lights.
/// WGSL twin: `shadow_caster_depth` in `shadows.wgsl` (the rasterised depth).
pub fn shadow_depth(view: &ShadowView, p: Vec3) -> f32 {
    let q = view.view_proj * p.extend(1.0);
    q.z / q.w
}

impl ShadowView {
    /// The view depth `w` of `p`: its distance from the light's eye along the view's axis.
    pub fn view_depth(&self, p: Vec3) -> f32 {
        -self.view.transform_point3(p).z
    }

    /// A perspective map's depth at view depth `w`: `f/(f − n)·(1 − n/w)`. WGSL twin:
    /// `perspective_depth`.
    pub fn depth_at(&self, w: f32) -> f32 {
        let (f, n) = (self.depth_range, self.near);
        f / (f - n) * (1.0 - n / w)
    }

    /// The view depth at which a perspective map stores `z`: `n·f / (f − z·(f − n))`,
    /// [`ShadowView::depth_at`]'s inverse. WGSL twin: `perspective_distance`.
    pub fn distance_of(&self, z: f32) -> f32 {
        let (f, n) = (self.depth_range, self.near);
        n * f / (f - z * (f - n)).max(1e-9)
    }

    /// World units per unit of stored depth at `p`, what turns the world-unit `bias` into
    /// the map's depth units there: the box's depth range (directional), or
    /// `dw/dz = (f − n)·w² / (f·n)` at `p`'s view depth `w` (spot, point).
    pub fn range_at(&self, p: Vec3) -> f32 {
        if self.perspective {
            let (f, n, w) = (self.depth_range, self.near, self.view_depth(p));
            (f - n) * w * w / (f * n)
        } else {
            self.depth_range
        }
    }

    /// What the shadow-map view shows of a surface at `p` (0 at the light, 1 at the far
    /// end): its stored depth (directional), or its view depth over the far distance (spot,
    /// point: their stored depth crowds near 1). WGSL twin: `shown_depth`.
    pub fn shown_depth(&self, p: Vec3) -> f32 {
        if self.perspective {
            self.view_depth(p) / self.depth_range
        } else {
            self.depth(p)
        }
    }
}

/// The shadow test of one texel: lit when `z − bias ≤ stored` (`z` and `bias` in the map's
/// depth units). WGSL twin: the comparison samplers' `LessEqual` in `shadows.wgsl`.
pub fn lit_by_texel(z: f32, bias: f32, stored: f32) -> bool {
    z - bias <= stored
}

/// Whether a point found in a directional cascade, `edge` from the edge of the part of its
/// map it may be looked up in (map units, 0..1), is looked up in the next cascade instead:
/// inside the band of width `band` at the edge, with a chance that falls linearly from 1 at
/// the edge to 0 at the band's inner side, drawn by the pixel's `noise` (0..1). Across the
/// band the share of pixels in the next cascade goes from 1 to 0, so the change of texel
/// size shows as a gradual dither instead of a line, and each pixel still makes one
/// lookup (a blend of both cascades would make two). WGSL twin: `takes_next_cascade`.
pub fn takes_next_cascade(edge: f32, band: f32, noise: f32) -> bool {
    band > 0.0 && edge < band && noise * band >= edge
}

/// PCSS's penumbra, in the same units as `light_size`'s reach at the receiver: by similar
/// triangles a light of size `light_size` behind a blocker at distance `d_blocker` from
/// it casts a penumbra `light_size · (d_receiver − d_blocker) / d_blocker` wide at distance
/// `d_receiver`. WGSL twin: `pcss_penumbra` in `shadows.wgsl`.
pub fn pcss_penumbra(d_receiver: f32, d_blocker: f32, light_size: f32) -> f32 {
    light_size * (d_receiver - d_blocker).max(0.0) / d_blocker.max(1e-4)
}

/// Depths at which PCSS's blocker search measures its blockers. WGSL twin:
/// `BLOCKER_STEPS` in `shadows.wgsl`.
pub const BLOCKER_STEPS: u32 = 8;

/// PCSS's blocker search made of shadow comparisons only (which every backend can do with
/// a depth texture, where reading it is not possible on wgpu's GL backend): with
/// `below(z)` the share of the search disc's taps that store a depth below `z`, measured
/// at [`BLOCKER_STEPS`] depths `z_j = z_r·(1 − t_j²)`, `t_j = 1 − j/n` (crowding towards
/// the receiver, where contact hardening needs the resolution), the blockers' mean depth is
/// `z_r − ∫₀^{z_r} below(z) dz / below(z_r)` (the trapezoid rule), `None` without
/// blockers. The GPU runs it in distances from the light (`z` a distance, `below(d)`
/// compared at the depth the map stores at `d`), which a perspective map's depth is not
/// linear in. WGSL twin: `blocker_distance` in `shadows.wgsl`.
pub fn mean_blocker_depth(z_receiver: f32, below: impl Fn(f32) -> f32) -> Option<f32> {
    let (mut integral, mut last, mut at) = (0.0, 0.0, 0.0);
    for j in 1..=BLOCKER_STEPS {
        let t = 1.0 - j as f32 / BLOCKER_STEPS as f32;
        let z = z_receiver * (1.0 - t * t);
        let f = below(z);
        integral += 0.5 * (last + f) * (z - at);
        last = f;
        at = z;
    }
    (last >= 1e-3).then(|| z_receiver - integral / last)
}

/// The far ends (view depth) of `count` cascades between `near` and `far`: the practical
/// split scheme, `d_i = λ·near·(far/near)^(i/n) + (1 − λ)·(near + (far − near)·i/n)` with
/// `λ = 0.75` (logarithmic splits give each cascade the same texels per depth ratio,
/// uniform ones the same per depth; the blend keeps the first cascade from being tiny).
pub fn cascade_splits(near: f32, far: f32, count: u32) -> Vec<f32> {
    let n = count.clamp(1, MAX_CASCADES);
    let lambda = 0.75;
    (1..=n)
        .map(|i| {
            let f = i as f32 / n as f32;
            let log = near * (far / near).powf(f);
            let uniform = near + (far - near) * f;
            lambda * log + (1.0 - lambda) * uniform
        })
        .collect()
}

/// The eight corners of the slice of `camera`'s frustum between view depths `d0` and `d1`.
pub fn frustum_slice(camera: &Camera, aspect: f32, d0: f32, d1: f32) -> [Vec3; 8] {
    let inverse = (camera.projection_matrix(aspect) * camera.view()).inverse();
    let mut out = [Vec3::ZERO; 8];
    let span = (camera.far - camera.near).max(1e-6);
    for (k, (x, y)) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let a = inverse.project_point3(Vec3::new(x, y, 0.0));
        let b = inverse.project_point3(Vec3::new(x, y, 1.0));
        // View depth is linear along a line: near at `a`, far at `b`.
        out[k] = a.lerp(b, (d0 - camera.near) / span);
        out[k + 4] = a.lerp(b, (d1 - camera.near) / span);
    }
    out
}

/// A rotation-only view looking along `direction`.
fn light_rotation(direction: Vec3) -> Mat4 {
    let d = direction.normalize_or(Vec3::NEG_Y);
    let up = if d.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    Mat4::look_to_rh(Vec3::ZERO, d, up)
}

/// The orthographic map of one cascade of a light travelling along `direction`: the
/// bounding sphere of the frustum slice `corners` (its radius rounded up to 1/64 of a
/// world unit, so it does not change as the camera turns), its centre moved to whole
/// texels in the light's frame, and a depth range from the casters' `bounds` (anything
/// between the light and the slice casts) to the far side of the sphere.
pub fn directional_cascade(
    corners: &[Vec3; 8],
    direction: Vec3,
    resolution: u32,
    bounds: (Vec3, Vec3),
) -> ShadowView {
    let centre = corners.iter().copied().sum::<Vec3>() / 8.0;
    let radius = corners
        .iter()
        .map(|c| c.distance(centre))
        .fold(0.0f32, f32::max);
    let radius = ((radius * 64.0).ceil() / 64.0).max(1.0 / 64.0);
    let view = light_rotation(direction);
    let texel = 2.0 * radius / resolution as f32;
    let c = view.transform_point3(centre);
    let snapped = Vec2::new((c.x / texel).floor() * texel, (c.y / texel).floor() * texel);
    // Depths along the light: view z is −(distance along `direction`).
    let mut nearest = -c.z - radius;
    for corner in box_corners(bounds.0, bounds.1) {
        nearest = nearest.min(-view.transform_point3(corner).z);
    }
    let near = nearest - 0.01 * radius;
    let far = -c.z + radius;
    let projection = Mat4::orthographic_rh(
        snapped.x - radius,
        snapped.x + radius,
        snapped.y - radius,
        snapped.y + radius,
        near,
        far,
    );
    ShadowView {
        view_proj: projection * view,
        view,
        eye: Vec3::ZERO,
        perspective: false,
        depth_range: far - near,
        near: 0.0,
        texel,
    }
}

/// The perspective map of a spot light: its cone's full angle (`2 · outer_deg`, at least
/// 2°, at most 170°), from `reach / 1000` to `reach`.
pub fn spot_view(
    position: Vec3,
    direction: Vec3,
    outer_deg: f32,
    resolution: u32,
    reach: f32,
) -> ShadowView {
    let d = direction.normalize_or(Vec3::NEG_Y);
    let up = if d.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let fov = (2.0 * outer_deg).clamp(2.0, 170.0).to_radians();
    let near = (reach * 1e-3).max(1e-3);
    let projection = Mat4::perspective_rh(fov, 1.0, near, reach);
    let view = Mat4::look_to_rh(position, d, up);
    ShadowView {
        view_proj: projection * view,
        view,
        eye: position,
        perspective: true,
        depth_range: reach,
        near,
        texel: 2.0 * (fov * 0.5).tan() / resolution as f32,
    }
}

/// The six 90° maps of a point light, in [`CubeFace`] order, with the dynamic cube map's
/// face views.
pub fn point_views(position: Vec3, resolution: u32, reach: f32) -> [ShadowView; 6] {
    let near = (reach * 1e-3).max(1e-3);
    let projection = face_projection(near, reach);
    CubeFace::ALL.map(|face| ShadowView {
        view_proj: projection * face_view(face, position),
        view: face_view(face, position),
        eye: position,
        perspective: true,
        depth_range: reach,
        near,
        texel: 2.0 / resolution as f32,
    })
}

/// The face of a point light's cube that shows direction `v` (its major axis), as
/// `shadow_visibility` in `shadows.wgsl` picks it.
pub fn point_face(v: Vec3) -> CubeFace {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        if v.x >= 0.0 {
            CubeFace::PosX
        } else {
            CubeFace::NegX
        }
    } else if a.y >= a.z {
        if v.y >= 0.0 {
            CubeFace::PosY
        } else {
            CubeFace::NegY
        }
    } else if v.z >= 0.0 {
        CubeFace::PosZ
    } else {
        CubeFace::NegZ
    }
}

/// Every map of `light` this frame: a directional light's cascades for `camera` (aspect
/// `aspect`), a spot light's one view, a point light's six; `bounds` are the casters'.
pub fn light_views(
    light: &Light,
    settings: &ShadowSettings,
    camera: &Camera,
    aspect: f32,
    bounds: (Vec3, Vec3),
) -> Vec<ShadowView> {
    // Far enough from a light at `p` to reach every caster.
    let reach = |p: Vec3| {
        let far = box_corners(bounds.0, bounds.1)
            .iter()
            .map(|c| c.distance(p))
            .fold(0.0f32, f32::max);
        (far * 1.01).max(0.1)
    };
    match *light {
        Light::Directional { direction, .. } => {
            let end = if settings.distance > 0.0 {
                settings.distance.min(camera.far)
            } else {
                camera.far
            };
            let splits =
                cascade_splits(camera.near, end.max(camera.near * 1.01), settings.cascades);
            let mut start = camera.near;
            splits
                .iter()
                .map(|&d| {
                    let corners = frustum_slice(camera, aspect, start, d);
                    start = d;
                    directional_cascade(&corners, direction, settings.resolution, bounds)
                })
                .collect()
        }
        Light::Spot {
            position,
            direction,
            outer_deg,
            ..
        } => vec![spot_view(
            position,
            direction,
            outer_deg,
            settings.resolution,
            reach(position),
        )],
        Light::Point { position, .. } => {
            point_views(position, settings.resolution, reach(position)).to_vec()
        }
    }
}

/// How many maps a light of this kind needs.
pub fn layers_of(light: &Light, settings: &ShadowSettings) -> u32 {
    match light {
        Light::Directional { .. } => settings.cascades.clamp(1, MAX_CASCADES),
        Light::Spot { .. } => 1,
        Light::Point { .. } => 6,
    }
}

/// The PCF tap `k` of a disc of `radius`, turned by `angle` (radians).
pub fn pcf_tap(k: usize, angle: f32, radius: f32) -> Vec2 {
    let [x, y] = POISSON_DISC[k % POISSON_DISC.len()];
    let (s, c) = angle.sin_cos();
    Vec2::new(c * x - s * y, s * x + c * y) * radius
}

/// Interleaved gradient noise (Jimenez 2014) at screen pixel `pixel` (the fragment's
/// centre, `x + 0.5`): `fract(52.9829189 · fract(0.06711056 x + 0.00583715 y))`, 0..1. The
/// PCF disc turns by `2π` times it. WGSL twin: `gradient_noise` in `shadows.wgsl`.
pub fn gradient_noise(pixel: Vec2) -> f32 {
    let fract = |x: f32| x - x.floor();
    fract(52.982_918 * fract(pixel.dot(Vec2::new(0.067_110_56, 0.005_837_15))))
}

/// PCSS's disc radius in texels: half the penumbra a light of `light_size` casts at the
/// receiver ([`pcss_penumbra`]; for a directional light, whose size is its angular
/// diameter in degrees, `(d_receiver − d_blocker) · 2 tan(size / 2)`) over a texel's world
/// size there, within `0.5..=16`. WGSL twin: `pcss_radius` in `shadows.wgsl`.
pub fn pcss_radius(
    d_receiver: f32,
    d_blocker: f32,
    (light_size, directional): (f32, bool),
    texel: f32,
) -> f32 {
    let width = if directional {
        (d_receiver - d_blocker) * 2.0 * (light_size.to_radians() * 0.5).tan()
    } else {
        pcss_penumbra(d_receiver, d_blocker, light_size)
    };
    (0.5 * width / texel).clamp(0.5, MAX_RADIUS)
}

/// What PCF and PCSS make of the disc's 16 comparisons (`taps`, each 0..1): where the
/// first four, at the rim, agree (all 0 or all 1) the pixel is wholly shadowed or lit and
/// the other twelve are not taken; otherwise the mean of all 16. WGSL twin: the last loop
/// of `shadow_visibility`.
pub fn pcf_visibility(taps: &[f32; 16]) -> f32 {
    if rim_agrees(taps) {
        taps[..4].iter().sum::<f32>() * 0.25
    } else {
        taps.iter().sum::<f32>() / 16.0
    }
}

/// Whether the disc's first four comparisons, at its rim, agree (all 0 or all 1), so that
/// [`pcf_visibility`] takes no other tap.
pub fn rim_agrees(taps: &[f32; 16]) -> bool {
    let rim: f32 = taps[..4].iter().sum();
    rim == 0.0 || rim == 4.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Projection;

    fn camera() -> Camera {
        Camera {
            position: Vec3::new(0.0, 2.0, 8.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 50.0 },
            near: 0.1,
            far: 60.0,
        }
    }

    #[test]
    fn splits_grow_and_end_at_far() {
        let s = cascade_splits(0.1, 60.0, 4);
        assert_eq!(s.len(), 4);
        assert!(s.windows(2).all(|w| w[0] < w[1]));
        assert!((s[3] - 60.0).abs() < 1e-3);
        // Between the logarithmic and the uniform split.
        assert!(s[0] > 0.1 * 600f32.powf(0.25) && s[0] < 0.1 + 59.9 / 4.0);
    }

    #[test]
    fn a_cascade_contains_its_slice_and_does_not_move_under_small_turns() {
        let cam = camera();
        let dir = Vec3::new(-0.4, -1.0, -0.3);
        let bounds = (Vec3::splat(-10.0), Vec3::splat(10.0));
        let corners = frustum_slice(&cam, 1.5, 0.1, 10.0);
        let v = directional_cascade(&corners, dir, 1024, bounds);
        for c in corners {
            let (uv, _) = v.uv(c);
            let z = v.depth(c);
            assert!(
                uv.min_element() >= -1e-4 && uv.max_element() <= 1.0001,
                "{uv}"
            );
            assert!((0.0..=1.0).contains(&z), "{z}");
        }
        // Casters above the slice (towards the light) are inside the depth range.
        assert!(v.depth(Vec3::new(0.0, 9.9, 0.0)) >= 0.0);
        // The map's texel grid stays put while the camera moves by less than a texel's
        // worth: a world point keeps its position inside its texel.
        let mut moved = cam;
        moved.position.x += 0.3 * v.texel;
        moved.target.x += 0.3 * v.texel;
        let w = directional_cascade(&frustum_slice(&moved, 1.5, 0.1, 10.0), dir, 1024, bounds);
        let p = Vec3::new(0.3, 0.0, -1.0);
        let texel = |s: &ShadowView| {
            let (uv, _) = s.uv(p);
            (uv * 1024.0).fract()
        };
        let (a, b) = (texel(&v), texel(&w));
        let d = (a - b).abs();
        assert!(
            d.max_element() < 1e-2 || (1.0 - d).min_element() < 1e-2,
            "{a} {b}"
        );
    }

    #[test]
    fn spot_and_point_maps_store_the_perspective_depth_of_their_view_depth() {
        let spot = spot_view(Vec3::new(0.0, 5.0, 0.0), Vec3::NEG_Y, 30.0, 512, 20.0);
        // The projection's own depth: glam's `perspective_rh` maps n to 0 and f to 1.
        assert!((spot.depth(Vec3::ZERO) - spot.depth_at(5.0)).abs() < 1e-6);
        assert!(spot.depth_at(spot.near).abs() < 1e-6);
        assert!((spot.depth_at(20.0) - 1.0).abs() < 1e-6);
        assert!((spot.distance_of(spot.depth_at(5.0)) - 5.0).abs() < 1e-3);
        assert!((spot.shown_depth(Vec3::ZERO) - 5.0 / 20.0).abs() < 1e-6);
        // A unit of depth spans dw/dz world units: a central difference's ratio.
        let (w, h) = (5.0f32, 0.1f32);
        let slope = 2.0 * h / (spot.depth_at(w + h) - spot.depth_at(w - h));
        let range = spot.range_at(Vec3::ZERO);
        assert!((slope - range).abs() / range < 2e-2, "{slope} {range}");
        let (uv, front) = spot.uv(Vec3::ZERO);
        assert!(front && (uv - Vec2::splat(0.5)).length() < 1e-5);
        let faces = point_views(Vec3::ONE, 256, 10.0);
        for (face, view) in CubeFace::ALL.into_iter().zip(faces) {
            let p = Vec3::ONE + face.axis() * 3.0;
            assert_eq!(point_face(p - Vec3::ONE), face);
            let (uv, front) = view.uv(p);
            assert!(
                front && (uv - Vec2::splat(0.5)).length() < 1e-4,
                "{face:?} {uv}"
            );
            assert!((view.depth(p) - view.depth_at(3.0)).abs() < 1e-6);
            assert!((view.shown_depth(p) - 0.3).abs() < 1e-6);
        }
    }

    #[test]
    fn the_penumbra_grows_from_contact_and_with_the_light() {
        assert_eq!(pcss_penumbra(1.0, 1.0, 0.5), 0.0);
        assert!(pcss_penumbra(2.0, 1.0, 0.5) > pcss_penumbra(1.5, 1.0, 0.5));
        assert!(pcss_penumbra(2.0, 1.0, 1.0) > pcss_penumbra(2.0, 1.0, 0.5));
        assert!((pcss_penumbra(3.0, 1.0, 0.5) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_blocker_search_finds_the_blockers_depth() {
        // Half the taps blocked at depth 0.3 (a step in `below`), the receiver at 0.8.
        let step = |zb: f32| move |z: f32| if z > zb { 0.5 } else { 0.0 };
        let found = mean_blocker_depth(0.8, step(0.3)).expect("blockers");
        // Within one step of the depths measured there.
        assert!((found - 0.3).abs() < 0.8 * 0.25, "{found}");
        // Near contact the depths crowd: a blocker just above the receiver is found close.
        let near = mean_blocker_depth(0.8, step(0.79)).expect("blockers");
        assert!(0.8 - near < 0.02, "{near}");
        assert!(mean_blocker_depth(0.8, |_| 0.0).is_none());
        // Deeper blockers (nearer the receiver) are found deeper.
        let a = mean_blocker_depth(0.8, step(0.2)).expect("blockers");
        let b = mean_blocker_depth(0.8, step(0.6)).expect("blockers");
        assert!(a < b);
    }

    #[test]
    fn the_poisson_disc_is_in_the_unit_disc_and_spread() {
        for (i, a) in POISSON_DISC.iter().enumerate() {
            assert!(Vec2::from(*a).length() <= 1.0 + 1e-3);
            for b in &POISSON_DISC[i + 1..] {
                assert!(
                    Vec2::from(*a).distance(Vec2::from(*b)) > 0.38,
                    "{a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn the_filter_takes_the_rim_where_it_agrees_and_every_tap_elsewhere() {
        let mut taps = [0.0; 16];
        // The rim wholly shadowed: the inner taps are not taken.
        taps[4..].fill(1.0);
        assert_eq!(pcf_visibility(&taps), 0.0);
        taps[..4].fill(1.0);
        taps[4..].fill(0.0);
        assert_eq!(pcf_visibility(&taps), 1.0);
        // The rim split: the mean of all 16.
        taps[0] = 0.5;
        assert_eq!(pcf_visibility(&taps), 3.5 / 16.0);
    }

    #[test]
    fn pcss_radius_is_half_the_penumbra_in_texels_within_its_range() {
        // A 0.3-wide light, blockers halfway: a penumbra of 0.3, 15 texels of 0.01.
        assert!((pcss_radius(4.0, 2.0, (0.3, false), 0.01) - 15.0).abs() < 1e-4);
        // A sun of 2°: (d_r − d_b)·2 tan(1°) = 0.0698 wide, 8.7 texels of 0.004.
        let sun = pcss_radius(12.0, 10.0, (2.0, true), 0.004);
        assert!((sun - 0.5 * 2.0 * 2.0 * 1f32.to_radians().tan() / 0.004).abs() < 1e-3);
        // Contact: at least half a texel; far: at most MAX_RADIUS.
        assert_eq!(pcss_radius(2.0, 2.0, (0.3, false), 0.01), 0.5);
        assert_eq!(pcss_radius(100.0, 1.0, (5.0, false), 0.01), MAX_RADIUS);
    }

    #[test]
    fn gradient_noise_spreads_over_the_unit_interval() {
        let values: Vec<f32> = (0..64)
            .flat_map(|y| (0..64).map(move |x| Vec2::new(x as f32 + 0.5, y as f32 + 0.5)))
            .map(gradient_noise)
            .collect();
        assert!(values.iter().all(|v| (0.0..1.0).contains(v)));
        // Each tenth of the interval holds about a tenth of the pixels.
        for k in 0..10 {
            let share = values.iter().filter(|&&v| (v * 10.0) as usize == k).count() as f32
                / values.len() as f32;
            assert!((share - 0.1).abs() < 0.03, "tenth {k}: {share}");
        }
    }
}
