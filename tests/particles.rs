//! Particle systems (techniques.md §10): the compute shader against the CPU reference, emission and
//! lifetimes, determinism, the neighbour rule, the GPU sort, colour over life, soft
//! particles.

mod common;

use glam::{Vec3, Vec4};
use mappa::assets::{ColorSpace, Image};
use mappa::gpu::SamplerOptions;
use mappa::render::{GpuScene, Renderer};
use mappa::scene::{SceneData, TextureData};
use mappa::techniques::particles::gpu::{GpuParticles, ParticleRenderer};
use mappa::techniques::particles::{
    Attractor, Burst, CpuParticles, Emitter, EmitterShape, Forces, NeighbourRule, Particle,
    ParticleBlend, ParticleSystem, Turbulence, gradient, quad_corners,
};

use common::gpu;

fn scene_with(systems: Vec<ParticleSystem>) -> SceneData {
    let mut data = SceneData::empty("particles");
    data.textures.push(TextureData {
        name: "white".into(),
        image: Image::from_rgba8(1, 1, vec![255; 4], ColorSpace::Srgb),
        sampler: SamplerOptions::default(),
    });
    data.particles = systems;
    data
}

/// The particle systems of `scene` on the GPU.
fn systems_of<'s>(renderer: &Renderer, scene: &'s GpuScene) -> &'s [GpuParticles] {
    &renderer
        .stage_part::<ParticleRenderer>(scene)
        .expect("the scene's particle systems")
        .1
        .systems
}

/// Runs `system` for `steps` on the GPU and returns its slots.
fn gpu_run(system: &ParticleSystem, steps: u64) -> Vec<Particle> {
    let gpu = gpu();
    let renderer = Renderer::new(&gpu).expect("renderer");
    let mut scene = renderer
        .prepare(scene_with(vec![system.clone()]))
        .expect("prepare");
    let (particles, systems) = renderer
        .stage_part_mut::<ParticleRenderer>(&mut scene)
        .expect("the scene's particle systems");
    systems.step_to(&gpu, particles, steps).expect("steps");
    let slots = systems.systems[0].read_particles(&gpu).expect("readback");
    gpu.check_validation().expect("no validation errors");
    slots
}

fn cpu_run(system: &ParticleSystem, steps: u64) -> Vec<Particle> {
    let mut sim = CpuParticles::new(system);
    for _ in 0..steps {
        sim.step(system);
    }
    sim.particles
}

/// Worst differences (position, velocity, age) between the CPU and GPU slots, and the
/// number of slots whose alive state differs.
fn compare(cpu: &[Particle], gpu: &[Particle]) -> (f32, f32, f32, usize) {
    assert_eq!(cpu.len(), gpu.len());
    let mut worst = (0.0f32, 0.0f32, 0.0f32, 0usize);
    for (a, b) in cpu.iter().zip(gpu) {
        if a.alive() != b.alive() {
            worst.3 += 1;
            continue;
        }
        if !a.alive() {
            continue;
        }
        let rel = |x: [f32; 3], y: [f32; 3]| {
            let (x, y) = (Vec3::from(x), Vec3::from(y));
            (x - y).length() / (1.0 + x.length())
        };
        worst.0 = worst.0.max(rel(a.position, b.position));
        worst.1 = worst.1.max(rel(a.velocity, b.velocity));
        worst.2 = worst.2.max((a.age - b.age).abs());
    }
    worst
}

fn base_system() -> ParticleSystem {
    ParticleSystem {
        name: "test".into(),
        capacity: 2048,
        seed: 5,
        emitters: vec![Emitter {
            shape: EmitterShape::Sphere,
            radius: 0.5,
            speed: [0.5, 2.0],
            lifetime: [0.4, 0.9],
            rate: 1500.0,
            bursts: vec![Burst {
                time: 0.1,
                count: 300,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, -9.81, 0.0),
            drag: 0.7,
            wind: Vec3::new(1.0, 0.0, -0.5),
            ..Forces::default()
        },
        ..ParticleSystem::default()
    }
}

#[test]
fn gpu_and_cpu_reference_agree_for_each_force_and_shape() {
    let mut cases: Vec<(&str, ParticleSystem)> = vec![("gravity, drag, wind", base_system())];
    let mut attractor = base_system();
    attractor.forces.attractor = Some(Attractor {
        position: Vec3::new(1.0, 0.5, 0.0),
        strength: 4.0,
    });
    cases.push(("attractor", attractor));
    let mut turbulence = base_system();
    turbulence.forces.turbulence = Some(Turbulence {
        strength: 3.0,
        frequency: 1.7,
        speed: 1.3,
    });
    cases.push(("turbulence", turbulence));
    for shape in [
        EmitterShape::Point,
        EmitterShape::Cone,
        EmitterShape::Box,
        EmitterShape::Disc,
    ] {
        let mut s = base_system();
        s.emitters[0].shape = shape;
        s.emitters[0].angle = 25.0;
        s.emitters[0].direction = Vec3::new(0.3, 1.0, 0.2);
        s.emitters[0].half_size = Vec3::new(0.5, 0.2, 0.3);
        cases.push(("shape", s));
    }
    let mut two = base_system();
    two.emitters.push(Emitter {
        shape: EmitterShape::Box,
        position: Vec3::new(2.0, 0.0, 0.0),
        half_size: Vec3::splat(0.3),
        rate: 400.0,
        lifetime: [0.2, 0.5],
        ..Emitter::default()
    });
    cases.push(("two emitters", two));
    for (what, system) in cases {
        system.validate().expect("valid test system");
        let steps = 45;
        let (cpu, gpu) = (cpu_run(&system, steps), gpu_run(&system, steps));
        let alive = cpu.iter().filter(|p| p.alive()).count();
        assert!(alive > 100, "{what}: only {alive} particles alive");
        let (dp, dv, da, state) = compare(&cpu, &gpu);
        assert_eq!(
            state, 0,
            "{what} {:?}: {state} slots alive on one side only",
            system.emitters[0].shape
        );
        assert!(
            dp < 1e-4 && dv < 1e-4 && da < 1e-6,
            "{what} {:?}: position {dp}, velocity {dv}, age {da}",
            system.emitters[0].shape
        );
    }
}

fn neighbour_system(rule: Option<NeighbourRule>) -> ParticleSystem {
    ParticleSystem {
        name: "crowd".into(),
        capacity: 1500,
        seed: 9,
        emitters: vec![Emitter {
            shape: EmitterShape::Box,
            half_size: Vec3::splat(0.6),
            speed: [0.0, 0.2],
            lifetime: [5.0, 5.0],
            bursts: vec![Burst {
                time: 0.0,
                count: 1500,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::ZERO,
            drag: 0.5,
            ..Forces::default()
        },
        neighbours: rule,
        ..ParticleSystem::default()
    }
}

#[test]
fn the_gpu_grid_neighbour_rule_matches_the_brute_force_reference() {
    let rule = NeighbourRule {
        radius: 0.12,
        strength: 6.0,
    };
    let system = neighbour_system(Some(rule));
    let steps = 20;
    let (cpu, gpu) = (cpu_run(&system, steps), gpu_run(&system, steps));
    let (dp, dv, _, state) = compare(&cpu, &gpu);
    assert_eq!(state, 0);
    assert!(dp < 1e-4 && dv < 1e-3, "position {dp}, velocity {dv}");
    // The rule did something: without it the particles end elsewhere.
    let off = gpu_run(&neighbour_system(None), steps);
    let moved = gpu
        .iter()
        .zip(&off)
        .filter(|(a, b)| (Vec3::from(a.position) - Vec3::from(b.position)).length() > 1e-4)
        .count();
    assert!(
        moved > 500,
        "only {moved} of 1500 particles felt their neighbours"
    );
}

#[test]
fn two_particles_closer_than_the_radius_move_apart_and_far_ones_do_not() {
    let make = |half: f32, rule: bool| ParticleSystem {
        name: "pair".into(),
        capacity: 2,
        seed: 3,
        emitters: vec![Emitter {
            shape: EmitterShape::Box,
            half_size: Vec3::splat(half),
            speed: [0.0, 0.0],
            lifetime: [10.0, 10.0],
            bursts: vec![Burst {
                time: 0.0,
                count: 2,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::ZERO,
            ..Forces::default()
        },
        neighbours: rule.then_some(NeighbourRule {
            radius: 0.5,
            strength: 2.0,
        }),
        ..ParticleSystem::default()
    };
    let distance = |slots: &[Particle]| {
        (Vec3::from(slots[0].position) - Vec3::from(slots[1].position)).length()
    };
    let start = distance(&gpu_run(&make(0.1, true), 1));
    assert!(start < 0.5, "the pair starts {start} apart");
    let later = distance(&gpu_run(&make(0.1, true), 30));
    assert!(later > start + 0.05, "close pair: {start} → {later}");
    let without = distance(&gpu_run(&make(0.1, false), 30));
    assert!(
        (without - start).abs() < 1e-5,
        "no rule: {start} → {without}"
    );
    let far_start = distance(&gpu_run(&make(3.0, true), 1));
    let far_later = distance(&gpu_run(&make(3.0, true), 30));
    if far_start > 0.5 {
        assert!((far_later - far_start).abs() < 1e-5, "far pair moved");
    }
}

#[test]
fn bursts_emit_exactly_k_and_particles_die_exactly_at_their_lifetime_on_the_gpu() {
    let system = ParticleSystem {
        capacity: 500,
        time_step: 1.0 / 64.0,
        emitters: vec![Emitter {
            lifetime: [0.5, 0.5],
            bursts: vec![Burst {
                time: 0.0,
                count: 321,
            }],
            ..Emitter::default()
        }],
        ..ParticleSystem::default()
    };
    let alive = |steps| gpu_run(&system, steps).iter().filter(|p| p.alive()).count();
    assert_eq!(alive(1), 321, "a burst of 321 emits 321");
    // Emitted at step 0 with age 0; 31 updates later age = 31/64 < 0.5, after 32 it is 0.5.
    assert_eq!(alive(32), 321);
    assert_eq!(alive(33), 0);
}

#[test]
fn the_particle_count_never_exceeds_the_capacity() {
    let mut system = base_system();
    system.capacity = 1700; // just above what the rate and burst can have alive
    system.validate().expect("fits");
    for steps in [10, 40, 80] {
        let slots = gpu_run(&system, steps);
        assert_eq!(slots.len(), 1700);
        let alive = slots.iter().filter(|p| p.alive()).count();
        let cpu_alive = cpu_run(&system, steps).iter().filter(|p| p.alive()).count();
        assert_eq!(alive, cpu_alive, "step {steps}");
        assert!(alive <= 1700);
    }
    system.capacity = 1000;
    assert!(system.validate().unwrap_err().contains("capacity"));
}

fn render_scene(data: SceneData, t: f32, size: (u32, u32)) -> mappa::gpu::RgbaImage {
    common::render(data, t, size.0, size.1, false)
}

#[test]
fn the_same_seed_gives_identical_frames_and_another_seed_does_not() {
    let data = mappa::scenes::load_builtin("fire").expect("fire");
    let a = render_scene(data.clone(), 2.0, (160, 120));
    let b = render_scene(data.clone(), 2.0, (160, 120));
    let differing = |x: &mappa::gpu::RgbaImage, y: &mappa::gpu::RgbaImage| {
        x.pixels().zip(y.pixels()).filter(|(p, q)| p != q).count()
    };
    assert_eq!(differing(&a, &b), 0, "same seed, different frames");
    let mut other = data;
    for s in &mut other.particles {
        s.seed += 100;
    }
    let c = render_scene(other, 2.0, (160, 120));
    assert!(differing(&a, &c) > 100, "another seed gives the same frame");
}

#[test]
fn rendering_a_time_twice_or_after_a_later_one_gives_the_same_frame() {
    // The simulation restarts when time goes back, so a frame depends only on its time.
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene: GpuScene = renderer
        .prepare(mappa::scenes::load_builtin("fire").unwrap())
        .unwrap();
    let first = renderer
        .render_image(&mut scene, 1.0, 96, 64, false)
        .unwrap();
    renderer
        .render_image(&mut scene, 1.5, 96, 64, false)
        .unwrap();
    let again = renderer
        .render_image(&mut scene, 1.0, 96, 64, false)
        .unwrap();
    assert!(first.pixels().zip(again.pixels()).all(|(p, q)| p == q));
}

#[test]
fn alpha_blended_particles_are_sorted_back_to_front_on_the_gpu() {
    let mut system = base_system();
    system.blend = ParticleBlend::Alpha;
    system.capacity = 3000; // not a power of two: padding is sorted last
    let mut data = scene_with(vec![system]);
    data.camera.position = Vec3::new(1.0, 2.0, 6.0);
    data.camera.target = Vec3::new(0.0, -0.5, 0.0);
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(data.clone()).unwrap();
    renderer
        .render_image(&mut scene, 0.5, 64, 64, false)
        .unwrap();
    let p = &systems_of(&renderer, &scene)[0];
    let order = p
        .read_order(&gpu)
        .unwrap()
        .expect("alpha systems are sorted");
    let slots = p.read_particles(&gpu).unwrap();
    let eye = data.camera.position;
    let forward = (data.camera.target - eye).normalize();
    let alive: Vec<bool> = slots.iter().map(|s| s.alive()).collect();
    let live = alive.iter().filter(|a| **a).count();
    assert!(live > 500, "{live} alive");
    // Live slots first, each no nearer than the next; then dead slots and padding.
    let depth = |i: u32| (Vec3::from(slots[i as usize].position) - eye).dot(forward);
    for (k, w) in order[..live].windows(2).enumerate() {
        assert!(
            alive[w[0] as usize] && alive[w[1] as usize],
            "dead slot at {k}"
        );
        assert!(depth(w[0]) >= depth(w[1]), "not back to front at {k}");
    }
    assert!(
        order[live..]
            .iter()
            .all(|&i| i as usize >= slots.len() || !alive[i as usize])
    );
    let mut seen = order.clone();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), order.len(), "the order is a permutation");
}

/// One big particle in front of the camera whose colour goes red → blue over its life.
fn one_particle(soft: f32) -> SceneData {
    let life = 2.0;
    let system = ParticleSystem {
        name: "probe".into(),
        capacity: 1,
        time_step: 1.0 / 64.0,
        emitters: vec![Emitter {
            speed: [0.0, 0.0],
            lifetime: [life, life],
            bursts: vec![Burst {
                time: 0.0,
                count: 1,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::ZERO,
            ..Forces::default()
        },
        color: vec![
            (0.0, Vec4::new(1.0, 0.0, 0.0, 1.0)),
            (1.0, Vec4::new(0.0, 0.0, 1.0, 1.0)),
        ],
        size: vec![(0.0, 2.0)],
        soft,
        ..ParticleSystem::default()
    };
    let mut data = scene_with(vec![system]);
    data.camera.position = Vec3::new(0.0, 0.0, 3.0);
    data.camera.target = Vec3::ZERO;
    data
}

#[test]
fn colour_over_life_on_the_gpu_follows_the_cpu_gradient() {
    let dt = 1.0 / 64.0;
    for steps in [1u32, 33, 65, 97, 120] {
        let data = one_particle(0.0);
        let stops = data.particles[0].color.clone();
        // After `steps` steps the particle emitted at step 0 is (steps − 1)·dt old.
        let t = steps as f32 * dt;
        let img = render_scene(data, t + 1e-3, (64, 64));
        let age = (steps - 1) as f32 * dt;
        let want = gradient(&stops, age / 2.0);
        let px = img.get_pixel(32, 32);
        let got = [px[0], px[1], px[2]].map(|c| mappa::assets::srgb_to_linear(c as f32 / 255.0));
        for k in 0..3 {
            // Additive over black: c·α; the white sprite is ≈ 1 at its centre.
            assert!(
                (got[k] - want[k] * want.w).abs() < 0.02,
                "step {steps}: channel {k} is {} (want {})",
                got[k],
                want[k] * want.w
            );
        }
    }
}

#[test]
fn soft_particles_fade_where_they_meet_the_scene_and_only_there() {
    // The big particle stands at z = 0 and a floor at y = -0.3 cuts through it: just above
    // the line where they meet, the floor behind the particle is close, so a soft particle
    // fades; at the top the background is far and it does not.
    let with_floor = |soft: f32| {
        let mut data = one_particle(soft);
        data.ambient = Vec3::ONE;
        data.push_object(
            "floor",
            mappa::assets::Mesh::plane(20.0, 20.0, 1),
            mappa::scene::MaterialData {
                base_color: Vec4::new(0.0, 0.0, 0.0, 1.0),
                ..Default::default()
            },
        )
        .position = Vec3::new(0.0, -0.3, 0.0);
        data
    };
    for msaa in [false, true] {
        let hard = common::render(with_floor(0.0), 0.5, 64, 64, msaa);
        let soft = common::render(with_floor(3.0), 0.5, 64, 64, msaa);
        let red = |img: &mappa::gpu::RgbaImage, y: u32| img.get_pixel(32, y)[0];
        // Find the floor's first row under the particle (where red disappears).
        let edge = (0..64u32)
            .find(|&y| y > 32 && red(&hard, y) < 10)
            .expect("the floor hides the bottom of the particle");
        let near = edge - 1;
        assert!(
            (red(&soft, near) as i32) < red(&hard, near) as i32 - 40,
            "msaa {msaa}: near the floor soft {} vs hard {}",
            red(&soft, near),
            red(&hard, near)
        );
        assert!(
            (red(&soft, 14) as i32 - red(&hard, 14) as i32).abs() <= 1,
            "msaa {msaa}: far from the floor soft {} vs hard {}",
            red(&soft, 14),
            red(&hard, 14)
        );
    }
}

#[test]
fn precomputed_quads_match_the_cpu_corners_and_draw_the_vertex_stages_frame() {
    // A spinning system with a size gradient, seen by a camera off the axes: the main view's
    // quads come from cs_particle_corners once a frame.
    let mut system = base_system();
    system.spin = 1.7;
    system.size = vec![(0.0, 0.05), (0.6, 0.2), (1.0, 0.1)];
    let mut data = scene_with(vec![system.clone()]);
    data.camera.position = Vec3::new(1.5, 1.0, 4.0);
    data.camera.target = Vec3::new(0.2, -0.3, 0.0);
    let (w, h, t) = (160u32, 120u32, 0.45);
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).expect("renderer");
    let mut scene = renderer.prepare(data.clone()).expect("prepare");
    let precomputed = renderer
        .render_image(&mut scene, t, w, h, false)
        .expect("render");
    let on_gpu = &systems_of(&renderer, &scene)[0];
    let slots = on_gpu.read_particles(&gpu).expect("slots");
    let quads = on_gpu
        .read_corners(&gpu)
        .expect("corners")
        .expect("2048 slots fit one binding");
    gpu.check_validation().expect("no validation errors");

    let camera = data.camera_at(t);
    let view_proj = camera.projection_matrix(w as f32 / h as f32) * camera.view();
    let v = camera.view();
    let row = |r: usize| Vec3::new(v.col(0)[r], v.col(1)[r], v.col(2)[r]);
    let view = mappa::techniques::billboard::BillboardView {
        eye: camera.position,
        forward: -row(2),
        up: row(1),
    };
    let alive = slots.iter().filter(|p| p.alive()).count();
    assert!(alive > 300, "the test needs live particles ({alive})");
    for (slot, p) in slots.iter().enumerate() {
        let gpu_clips = &quads.clips[4 * slot..4 * slot + 4];
        if !p.alive() {
            assert!(
                gpu_clips.iter().all(|c| *c == [0.0, 0.0, -2.0, 1.0]),
                "slot {slot}"
            );
            continue;
        }
        let corners = quad_corners(&system, slot as u32, p, &view);
        for (k, (corner, got)) in corners.iter().zip(gpu_clips).enumerate() {
            let want = view_proj * corner.extend(1.0);
            let err = (Vec4::from(*got) - want).abs().max_element();
            assert!(
                err < 1e-4 * (1.0 + want.w.abs()),
                "slot {slot} corner {k}: {got:?} vs {want}"
            );
        }
        let want = gradient(&system.color, (p.age / p.lifetime).clamp(0.0, 1.0));
        let err = (Vec4::from(quads.colors[slot]) - want).abs().max_element();
        assert!(err < 1e-5, "slot {slot} colour");
    }

    // The quads the vertex stage computes itself (as capture views do) draw the same frame.
    renderer
        .stage_participant_mut::<ParticleRenderer>()
        .expect("particles are a stage participant")
        .precomputed_corners = false;
    let mut scene = renderer.prepare(data).expect("prepare");
    let vertex_stage = renderer
        .render_image(&mut scene, t, w, h, false)
        .expect("render");
    let worst = precomputed
        .pixels()
        .zip(vertex_stage.pixels())
        .flat_map(|(p, q)| (0..4).map(move |c| p[c].abs_diff(q[c])))
        .max()
        .unwrap_or(0);
    assert!(worst <= 1, "the two paths differ by {worst}");
    assert!(
        precomputed.pixels().filter(|p| p[0] > 20).count() > 200,
        "the particles must be visible"
    );
}
