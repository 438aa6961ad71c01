//! Ten steps of the contact bench's grid (158 x 158 separated quads) on one thread, for
//! instruction counts (`valgrind --tool=callgrind`).
#[path = "../benches/common/mod.rs"]
mod common;
use flem_contact::{ContactSystem, Par};
fn main() {
    let g = common::grid(158);
    let du = vec![[0.0; 2]; g.x.len()];
    let mut force = vec![[0.0; 2]; g.x.len()];
    let mut sys = ContactSystem::new(common::config());
    sys.update_topology(&g.elements, &g.material, &g.group, &g.x)
        .unwrap();
    sys.set_keep_records(false);
    let mut n = 0;
    for _ in 0..11 {
        n += sys
            .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, Par::Seq)
            .unwrap()
            .contacts;
    }
    println!("{n}");
}
