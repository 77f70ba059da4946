// Particle storage shared by the simulation, the sort and the draw (techniques.md §10).
// CPU twin: `techniques::particles::Particle` (32 bytes).

struct Particle {
    // xyz: world position; w: age in seconds.
    pos_age: vec4f,
    // xyz: world velocity; w: lifetime in seconds (0 in a slot never used).
    vel_life: vec4f,
};

fn particle_alive(p: Particle) -> bool {
    return p.pos_age.w < p.vel_life.w;
}

// PCG hash (Jarzynski & Olano 2020), the generator of the simulation and the draw. CPU twin:
// `techniques::particles::pcg`.
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}
