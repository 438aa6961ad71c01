//! The contact benches' model, shared with the root bench `contact_against_elements`: a
//! grid of `n x n` fully separated unit quads (every element its own group) at a pitch of
//! 0.99, so that every node lies 1 % inside its neighbours, with a jitter of 0.004, and
//! one contact law (k_n 1.614e6, k_s 4.03e5 N/m per m, 30 degrees, c 9806.65 Pa, a normal
//! damping ratio of 0.1, margin 0.02 m, depth limit 0.1 m).

use flem_contact::{ContactConfig, ContactParams};

/// Connectivity, materials, junctions, positions and masses of the grid.
pub struct Grid {
    pub elements: Vec<[u32; 4]>,
    pub material: Vec<u32>,
    pub group: Vec<u32>,
    pub x: Vec<[f64; 2]>,
    pub mass: Vec<f64>,
}

pub fn grid(n: usize) -> Grid {
    let (h, pitch) = (1.0, 0.99);
    let mut seed = 0x9e3779b97f4a7c15u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut g = Grid {
        elements: Vec::new(),
        material: Vec::new(),
        group: Vec::new(),
        x: Vec::new(),
        mass: Vec::new(),
    };
    for j in 0..n {
        for i in 0..n {
            let n0 = g.x.len() as u32;
            g.elements.push([n0, n0 + 1, n0 + 2, n0 + 3]);
            g.material.push(0);
            let (x0, y0) = (i as f64 * pitch, j as f64 * pitch);
            for (dx, dy) in [(0.0, 0.0), (h, 0.0), (h, h), (0.0, h)] {
                g.group.push(g.x.len() as u32);
                g.x.push([x0 + dx + 0.004 * rnd(), y0 + dy + 0.004 * rnd()]);
                g.mass.push(0.25);
            }
        }
    }
    g
}

pub fn config() -> ContactConfig {
    let p = ContactParams {
        normal_stiffness: 1.614e6,
        shear_stiffness: 4.03e5,
        friction: 30f64.to_radians(),
        cohesion: 9806.65,
        damping_ratio: 0.1,
    };
    ContactConfig::uniform(0.02, 0.1, p).unwrap()
}
