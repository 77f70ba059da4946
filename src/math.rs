//! The CPU reference of every formula mappa puts in a shader, plus the camera.
//!
//! Each function here has a WGSL twin; tests render with the GPU and compare against these.

use glam::{Mat4, Vec3};

/// How the camera projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Perspective with a vertical field of view in degrees.
    Perspective {
        /// Vertical field of view, degrees.
        fov_y_deg: f32,
    },
    /// Orthographic showing `height` world units vertically.
    Orthographic {
        /// Visible height in world units.
        height: f32,
    },
}

/// A look-at camera. View space looks down -Z, depth maps to wgpu's [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub position: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Approximate up direction.
    pub up: Vec3,
    /// Projection.
    pub projection: Projection,
    /// Near plane distance (> 0).
    pub near: f32,
    /// Far plane distance (> near).
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            position: Vec3::new(0.0, 2.0, 6.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 45.0 },
            near: 0.1,
            far: 100.0,
        }
    }
}

impl Camera {
    /// World → view matrix.
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.position, self.target, self.up)
    }

    /// View → clip matrix for an image of `aspect` = width / height.
    pub fn projection_matrix(&self, aspect: f32) -> Mat4 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => {
                Mat4::perspective_rh(fov_y_deg.to_radians(), aspect, self.near, self.far)
            }
            Projection::Orthographic { height } => {
                let (h, w) = (height * 0.5, height * 0.5 * aspect);
                Mat4::orthographic_rh(-w, w, -h, h, self.near, self.far)
            }
        }
    }

    /// World → clip.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection_matrix(aspect) * self.view()
    }

    /// The camera moved on a circle about `target`'s vertical axis by `angle_deg`
    /// (positive = counter-clockwise seen from above), keeping height and distance.
    pub fn orbited(&self, angle_deg: f32) -> Camera {
        let offset = self.position - self.target;
        let rot = glam::Quat::from_rotation_y(angle_deg.to_radians());
        Camera {
            position: self.target + rot * offset,
            ..*self
        }
    }

    /// A camera looking at `target` from `distance` at the given yaw (about +Y, from +Z)
    /// and pitch (up from the horizon), both in degrees.
    pub fn orbit(target: Vec3, distance: f32, yaw_deg: f32, pitch_deg: f32) -> Camera {
        let (yaw, pitch) = (yaw_deg.to_radians(), pitch_deg.to_radians());
        let dir = Vec3::new(
            yaw.sin() * pitch.cos(),
            pitch.sin(),
            yaw.cos() * pitch.cos(),
        );
        Camera {
            position: target + dir * distance,
            target,
            ..Camera::default()
        }
    }
}

/// A light of the Phong model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Parallel rays travelling along `direction` (the sun).
    Directional {
        /// Direction the light travels (from the light towards the scene).
        direction: Vec3,
        /// Linear RGB colour.
        color: Vec3,
        /// Multiplier.
        intensity: f32,
    },
    /// A point light with attenuation `1 / (c + l·d + q·d²)`.
    Point {
        /// Position.
        position: Vec3,
        /// Linear RGB colour.
        color: Vec3,
        /// Multiplier.
        intensity: f32,
        /// Constant, linear and quadratic attenuation coefficients.
        attenuation: Vec3,
        /// Where the light ends ([`range_window`]); `f32::INFINITY`: nowhere.
        range: f32,
    },
    /// A point light whose light leaves in a cone about `direction`: full inside
    /// `inner_deg` of it, none outside `outer_deg`, [`spot_cone`] between.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit axis of the cone (the way the light shines).
        direction: Vec3,
        /// Linear RGB colour.
        color: Vec3,
        /// Multiplier.
        intensity: f32,
        /// Constant, linear and quadratic attenuation coefficients.
        attenuation: Vec3,
        /// Where the light ends ([`range_window`]); `f32::INFINITY`: nowhere.
        range: f32,
        /// Half-angle of the fully lit cone, degrees.
        inner_deg: f32,
        /// Half-angle where the light ends, degrees (`inner_deg < outer_deg <= 90`).
        outer_deg: f32,
    },
}

impl Light {
    /// Where the light is (`None` for a directional light).
    pub fn position(&self) -> Option<Vec3> {
        match *self {
            Light::Directional { .. } => None,
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(position),
        }
    }
}

/// Where the ray `o + s·d` meets the triangle `[a, b, c]` (Möller–Trumbore): its `s > 0`,
/// from either side.
pub fn ray_triangle(o: Vec3, d: Vec3, [a, b, c]: [Vec3; 3]) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let q = d.cross(e2);
    let det = e1.dot(q);
    if det.abs() < 1e-12 {
        return None;
    }
    let f = 1.0 / det;
    let w = o - a;
    let u = f * w.dot(q);
    let r = w.cross(e1);
    let v = f * d.dot(r);
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    let s = f * e2.dot(r);
    (s > 0.0).then_some(s)
}

/// GLSL/WGSL's `smoothstep`: 0 below `e0`, 1 above `e1`, `t²(3 − 2t)` between.
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A spot light's cone factor for a point seen from the light at angle `θ` from its axis
/// (`cos_angle = cos θ`): `t = clamp((cos θ − cos outer) / (cos inner − cos outer), 0, 1)`,
/// factor `t²` (`KHR_lights_punctual`'s smooth falloff). WGSL twin: `spot_cone` in
/// `render/lit.wgsl`.
pub fn spot_cone(cos_angle: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let t = ((cos_angle - cos_outer) / (cos_inner - cos_outer).max(1e-4)).clamp(0.0, 1.0);
    t * t
}

/// Surface parameters of the Blinn-Phong model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhongMaterial {
    /// Diffuse (and ambient) reflectance, linear RGB.
    pub albedo: Vec3,
    /// Specular reflectance `k_s`.
    pub specular: Vec3,
    /// Specular exponent (shininess).
    pub shininess: f32,
}

/// The Blinn-Phong terms `(albedo, k_s, shininess)` of a metallic-roughness surface shaded
/// `shading = "phong"` (a stand-in for [`crate::techniques::pbr`], which `"pbr"` runs):
///
/// - `albedo = base·(1 − metallic)` (metals have no diffuse term),
/// - `k_s = mix(0.04, base, metallic)` (dielectrics reflect about 4 % at normal incidence,
///   metals their base colour),
/// - `shininess = 2/α² − 2` with `α = roughness²` (the exponent whose Blinn-Phong lobe
///   matches a Beckmann distribution of that roughness), held to 1..=2048.
///
/// WGSL twin: `metallic_roughness_terms` in `render/lit.wgsl`.
pub fn metallic_roughness_terms(base: Vec3, metallic: f32, roughness: f32) -> (Vec3, Vec3, f32) {
    let m = metallic.clamp(0.0, 1.0);
    let alpha = (roughness.clamp(0.0, 1.0) * roughness.clamp(0.0, 1.0)).max(1e-3);
    let shininess = (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 2048.0);
    (base * (1.0 - m), Vec3::splat(0.04).lerp(base, m), shininess)
}

/// The unit direction from `p` towards a light at `position` and the radiance it brings
/// there, `I / (c + l·d + q·d²)`.
fn point_radiance(
    position: Vec3,
    radiance: Vec3,
    (attenuation, range): (Vec3, f32),
    p: Vec3,
) -> (Vec3, Vec3) {
    let d = position - p;
    let dist = d.length();
    let att = 1.0 / (attenuation.x + attenuation.y * dist + attenuation.z * dist * dist).max(1e-6);
    (
        d / dist.max(1e-6),
        radiance * (att * range_window(dist, range)),
    )
}

/// The cut-off of a light with a `range` (`KHR_lights_punctual`'s recommended window):
/// `clamp(1 − (d/range)⁴, 0, 1)`, 1 for an infinite range. WGSL twin in
/// `light_incidence` of `render/lit.wgsl` (which reads `1/range`, 0 for none).
pub fn range_window(distance: f32, range: f32) -> f32 {
    let x = distance / range;
    (1.0 - x * x * x * x).clamp(0.0, 1.0)
}

/// A material's texture-coordinate transform, glTF's `KHR_texture_transform` with mappa's
/// `uv_scale` as its scale: `uv' = offset + R(rotation)·(scale ⊙ uv)`, where
/// `R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]` (rows; the extension's matrix, which turns
/// the UVs counter-clockwise in its top-down frame and so the image clockwise). WGSL twin
/// in `material_uv` of `render/lit.wgsl` (and `map_uv` for a texture's own transform).
pub fn texture_transform(
    uv: glam::Vec2,
    scale: glam::Vec2,
    rotation: f32,
    offset: glam::Vec2,
) -> glam::Vec2 {
    let s = uv * scale;
    let (sin, cos) = rotation.sin_cos();
    offset + glam::Vec2::new(cos * s.x + sin * s.y, -sin * s.x + cos * s.y)
}

/// [`texture_transform`] as an affine map, `uv' = M·uv + offset` with `M = R(rotation)·S`:
/// the form a texture's own transform reaches the shader in (`map_uv` in
/// `render/lit.wgsl`).
pub fn texture_transform_affine(
    scale: glam::Vec2,
    rotation: f32,
    offset: glam::Vec2,
) -> glam::Affine2 {
    let (sin, cos) = rotation.sin_cos();
    let rotate = glam::Mat2::from_cols(glam::Vec2::new(cos, -sin), glam::Vec2::new(sin, cos));
    glam::Affine2::from_mat2_translation(rotate * glam::Mat2::from_diagonal(scale), offset)
}

/// glTF's ambient occlusion of a texel's red channel `r` at `strength` (0..=1):
/// `ao = 1 + strength·(r − 1)`, the factor of the ambient and environment terms (direct
/// light is not occluded). WGSL twin: `occlusion_factor` in `render/lit.wgsl`.
pub fn occlusion_factor(r: f32, strength: f32) -> f32 {
    1.0 + strength * (r - 1.0)
}

/// The unit direction from `p` towards `light` and the radiance it brings there:
/// `color·intensity` for a directional light, times `1/(c + l·d + q·d²)` for point and spot
/// lights and a spot light's cone ([`spot_cone`]). WGSL twin: the head of the light loops
/// in `render/lit.wgsl`.
pub fn light_incidence(light: &Light, p: Vec3) -> (Vec3, Vec3) {
    match *light {
        Light::Directional {
            direction,
            color,
            intensity,
        } => (-direction.normalize_or_zero(), color * intensity),
        Light::Point {
            position,
            color,
            intensity,
            attenuation,
            range,
        } => point_radiance(position, color * intensity, (attenuation, range), p),
        Light::Spot {
            position,
            direction,
            color,
            intensity,
            attenuation,
            range,
            inner_deg,
            outer_deg,
        } => {
            let (l, radiance) =
                point_radiance(position, color * intensity, (attenuation, range), p);
            let cone = spot_cone(
                direction.dot(-l),
                inner_deg.to_radians().cos(),
                outer_deg.to_radians().cos(),
            );
            (l, radiance * cone)
        }
    }
}

/// Blinn-Phong shading of one point (the lecture's Phong model with the half vector):
///
/// `c = ambient·albedo + Σ_lights att·I·(albedo·max(n·l, 0) + k_s·max(n·h, 0)^shininess)`,
/// `h = normalize(l + v)`, the specular term only where `n·l > 0`.
///
/// `n` is the unit normal, `p` the point, `eye` the camera position; colours are linear.
/// WGSL twin: `shade_blinn_phong` in `render/lit.wgsl`.
pub fn blinn_phong(
    n: Vec3,
    p: Vec3,
    eye: Vec3,
    lights: &[Light],
    ambient: Vec3,
    material: &PhongMaterial,
) -> Vec3 {
    let v = (eye - p).normalize_or_zero();
    let mut c = ambient * material.albedo;
    for light in lights {
        let (l, radiance) = light_incidence(light, p);
        let ndl = n.dot(l);
        if ndl > 0.0 {
            let h = (l + v).normalize_or_zero();
            let spec = n.dot(h).max(0.0).powf(material.shininess);
            c += radiance * (material.albedo * ndl + material.specular * spec);
        }
    }
    c
}

/// Intersects the ray `origin + t·dir` with a sphere; returns the nearest `t >= 0`.
pub fn ray_sphere(origin: Vec3, dir: Vec3, centre: Vec3, radius: f32) -> Option<f32> {
    let oc = origin - centre;
    let b = oc.dot(dir);
    let c = oc.dot(oc) - radius * radius;
    let disc = b * b - c * dir.dot(dir);
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / dir.dot(dir);
    (t >= 0.0).then_some(t)
}

/// The world-space ray through pixel centre `(px, py)` of a `width`×`height` image.
pub fn pixel_ray(camera: &Camera, px: f32, py: f32, width: u32, height: u32) -> (Vec3, Vec3) {
    let inv = camera
        .view_projection(width as f32 / height as f32)
        .inverse();
    let ndc_x = (px + 0.5) / width as f32 * 2.0 - 1.0;
    let ndc_y = 1.0 - (py + 0.5) / height as f32 * 2.0;
    let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    (near, (far - near).normalize())
}

/// The eight corners of the box `lo..hi`.
pub fn box_corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// The box around the box `lo..hi` moved by each of `transforms` (infinite and inverted
/// without transforms).
pub fn bounds_under(
    lo: Vec3,
    hi: Vec3,
    transforms: impl IntoIterator<Item = Mat4>,
) -> (Vec3, Vec3) {
    let corners = box_corners(lo, hi);
    bounds_of(
        transforms
            .into_iter()
            .flat_map(|m| corners.map(|c| m.transform_point3(c))),
    )
}

/// The box around `points`, `(min, max)` (infinite and inverted without points).
pub fn bounds_of(points: impl IntoIterator<Item = Vec3>) -> (Vec3, Vec3) {
    points
        .into_iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), p| {
            (a.min(p), b.max(p))
        })
}

/// The angle, in degrees within `[0, 360)`, that a rate of `rate_deg_per_s` turns in `t`
/// seconds. The product is taken and reduced in f64, so that a large time (`--time 3e38`)
/// gives a finite angle instead of an f32 product that overflows or loses every digit.
pub fn turned_degrees(rate_deg_per_s: f32, t: f32) -> f32 {
    (f64::from(rate_deg_per_s) * f64::from(t)).rem_euclid(360.0) as f32
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_range_window_is_khr_lights_punctuals_recommended_cut_off() {
        // max(min(1 − (d/range)⁴, 1), 0): 1 at the light, 1 − 1/16 halfway, 0 from the
        // range on; no range, no cut-off.
        assert_eq!(range_window(0.0, 4.0), 1.0);
        assert!((range_window(2.0, 4.0) - 0.9375).abs() < 1e-6);
        assert_eq!(range_window(4.0, 4.0), 0.0);
        assert_eq!(range_window(9.0, 4.0), 0.0);
        assert_eq!(range_window(1.0e6, f32::INFINITY), 1.0);
        let light = Light::Point {
            position: Vec3::ZERO,
            color: Vec3::ONE,
            intensity: 1.0,
            attenuation: Vec3::new(0.0, 0.0, 1.0),
            range: 4.0,
        };
        // Inverse square times the window.
        let (_, e) = light_incidence(&light, Vec3::new(2.0, 0.0, 0.0));
        assert!((e.x - 0.9375 / 4.0).abs() < 1e-6, "{e}");
        assert_eq!(
            light_incidence(&light, Vec3::new(0.0, 5.0, 0.0)).1,
            Vec3::ZERO
        );
    }

    use super::*;

    #[test]
    fn the_affine_form_is_the_transform() {
        let (s, r, o) = (glam::Vec2::new(2.0, 0.5), 0.7, glam::Vec2::new(0.1, -0.3));
        let a = texture_transform_affine(s, r, o);
        for uv in [
            glam::Vec2::ZERO,
            glam::Vec2::new(0.3, 0.8),
            glam::Vec2::new(-2.0, 5.0),
        ] {
            let t = texture_transform(uv, s, r, o);
            assert!(a.transform_point2(uv).distance(t) < 1e-5, "{uv}");
        }
    }

    #[test]
    fn texture_transform_is_the_extensions_matrix() {
        // KHR_texture_transform: translation · rotation · scale with the rotation matrix
        // [[cos, sin], [-sin, cos]]: a quarter turn takes (1, 0) to (0, -1), and the
        // offset is added last.
        let quarter = std::f32::consts::FRAC_PI_2;
        let t = texture_transform(glam::Vec2::X, glam::Vec2::ONE, quarter, glam::Vec2::ZERO);
        assert!((t - glam::Vec2::new(0.0, -1.0)).length() < 1e-6, "{t}");
        let t = texture_transform(
            glam::Vec2::new(1.0, 1.0),
            glam::Vec2::new(2.0, 3.0),
            0.0,
            glam::Vec2::new(0.5, -0.5),
        );
        assert_eq!(t, glam::Vec2::new(2.5, 2.5));
    }

    #[test]
    fn perspective_depth_is_zero_to_one() {
        let cam = Camera::default();
        let vp = cam.view_projection(1.0);
        let dir = (cam.target - cam.position).normalize();
        let near = vp.project_point3(cam.position + dir * cam.near);
        let far = vp.project_point3(cam.position + dir * cam.far);
        assert!(near.z.abs() < 1e-5, "{near}");
        assert!((far.z - 1.0).abs() < 1e-4, "{far}");
    }

    #[test]
    fn orbit_keeps_distance_and_height() {
        let cam = Camera::default();
        let o = cam.orbited(90.0);
        assert!((o.position.length() - cam.position.length()).abs() < 1e-5);
        assert!((o.position.y - cam.position.y).abs() < 1e-6);
        // Counter-clockwise from above: +Z goes to +X.
        assert!(o.position.x > 5.9, "{}", o.position);
    }

    #[test]
    fn lambert_term_follows_cosine_and_specular_peaks_on_the_half_vector() {
        let m = PhongMaterial {
            albedo: Vec3::ONE,
            specular: Vec3::ZERO,
            shininess: 1.0,
        };
        let sun = [Light::Directional {
            direction: -Vec3::Y,
            color: Vec3::ONE,
            intensity: 1.0,
        }];
        let eye = Vec3::new(0.0, 10.0, 0.0);
        let up = blinn_phong(Vec3::Y, Vec3::ZERO, eye, &sun, Vec3::ZERO, &m);
        let tilted_n = Vec3::new(1.0, 1.0, 0.0).normalize();
        let tilted = blinn_phong(tilted_n, Vec3::ZERO, eye, &sun, Vec3::ZERO, &m);
        assert!((up.x - 1.0).abs() < 1e-6);
        assert!((tilted.x - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        let back = blinn_phong(-Vec3::Y, Vec3::ZERO, eye, &sun, Vec3::splat(0.1), &m);
        assert_eq!(back, Vec3::splat(0.1));
        let shiny = PhongMaterial {
            albedo: Vec3::ZERO,
            specular: Vec3::ONE,
            shininess: 64.0,
        };
        let on_h = blinn_phong(Vec3::Y, Vec3::ZERO, eye, &sun, Vec3::ZERO, &shiny);
        let off_h = blinn_phong(tilted_n, Vec3::ZERO, eye, &sun, Vec3::ZERO, &shiny);
        assert!((on_h.x - 1.0).abs() < 1e-5 && off_h.x < 0.01);
    }

    #[test]
    fn point_light_attenuates_with_distance() {
        let m = PhongMaterial {
            albedo: Vec3::ONE,
            specular: Vec3::ZERO,
            shininess: 1.0,
        };
        let light = |y: f32| Light::Point {
            position: Vec3::new(0.0, y, 0.0),
            color: Vec3::ONE,
            intensity: 1.0,
            attenuation: Vec3::new(1.0, 0.0, 1.0),
            range: f32::INFINITY,
        };
        let near = blinn_phong(Vec3::Y, Vec3::ZERO, Vec3::Y, &[light(1.0)], Vec3::ZERO, &m);
        let far = blinn_phong(Vec3::Y, Vec3::ZERO, Vec3::Y, &[light(3.0)], Vec3::ZERO, &m);
        assert!((near.x - 0.5).abs() < 1e-6 && (far.x - 0.1).abs() < 1e-6);
    }

    #[test]
    fn pixel_ray_through_centre_hits_target() {
        let cam = Camera::default();
        let (o, d) = pixel_ray(&cam, 31.5, 31.5, 64, 64);
        let to_target = (cam.target - o).normalize();
        assert!(d.dot(to_target) > 0.9999);
        assert!(ray_sphere(o, d, Vec3::ZERO, 1.0).is_some());
    }
}
