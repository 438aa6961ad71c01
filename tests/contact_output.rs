//! Contacts in the output: each frame of a model with contact has the contact table
//! (`contact_node`, `contact_element`, `contact_local`, `contact_point`,
//! `contact_normal_force`, `contact_shear_force`, `contact_sliding`, attribute
//! `n_contacts`) and the per-element-node `contact_force` field (in the XDMF).

use std::path::Path;
use std::process::Command;

mod common;
use flem::core::stage::{run_stage, Control, ObserverResult, StageObserver, StepInfo};
use flem::core::{Model, Par, Solver, State};

const SCENARIO: &str = r#"
gravity = [0.0, -9.81]

[[mesh.region]]
name = "base"
kind = "rectangle"
origin = [0.0, 0.0]
size = [4.0, 1.0]
divisions = [8, 2]
material = "rock"

[[mesh.region]]
name = "block"
kind = "rectangle"
origin = [1.25, 1.0001]
size = [1.0, 1.0]
divisions = [2, 2]
material = "rock"

[[material]]
name = "rock"
model = "elastic"
density = 2000.0
young = 1.0e9
poisson = 0.25

[contact]
normal_stiffness = 1.0e8
shear_stiffness = 1.0e8
friction = 30.0

[[boundary]]
nodes = "base.bottom"
fix = "xy"

[[stage]]
name = "settle"
kind = "equilibrium"
tolerance = 1e-8
max_steps = 200000

[output]
file = "block.h5"
every_steps = 500
"#;

#[test]
fn frames_hold_the_contact_table_and_forces() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("contact_output");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("block.toml");
    std::fs::write(&path, SCENARIO).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_flem"))
        .arg("run")
        .arg(&path)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reader = flem::io::output::H5Reader::open(&dir.join("block.h5")).unwrap();
    let n = reader.frame_count();
    assert!(n >= 2);
    let last = reader.frame(n - 1).unwrap();
    let normal = last
        .field("contact_normal_force")
        .unwrap()
        .data
        .to_f64_vec();
    let nodes = last.field("contact_node").unwrap().data.to_f64_vec();
    assert_eq!(normal.len(), 8, "8 element-node contacts at rest");
    assert_eq!(nodes.len(), normal.len());
    assert!(normal.iter().all(|&f| f >= 0.0));
    let sliding = last.field("contact_sliding").unwrap().data.to_f64_vec();
    assert!(sliding.iter().all(|&s| s == 0.0), "nothing slides at rest");
    // The contact force field: sums to zero (momentum), and the block (element nodes of
    // elements 16..20, the second region) receives its weight, upwards.
    let force = last.field("contact_force").unwrap().data.to_f64_vec();
    let (mut sum, mut on_block) = ([0.0; 2], 0.0);
    for (en, f) in force.chunks(2).enumerate() {
        sum[0] += f[0];
        sum[1] += f[1];
        if en / 4 >= 16 {
            on_block += f[1];
        }
    }
    let weight = 2000.0 * 9.81;
    println!("contact force sum {sum:?}, on the block {on_block} N/m (weight {weight})");
    assert!(sum[0].abs() + sum[1].abs() < 1e-9 * weight);
    assert!((on_block - weight).abs() < 0.005 * weight);
    // The XDMF lists the contact force for ParaView.
    let xdmf = std::fs::read_to_string(dir.join("block.xdmf")).unwrap();
    assert!(xdmf.contains("contact_force"), "{xdmf}");
}

/// Asks for the contacts after every step, but says before a step that it may want
/// them only at the steps that are multiples of `every`.
struct Picky {
    every: u64,
    /// (step, records) of every offer.
    offered: Vec<(u64, usize)>,
    /// (step, contacts) of every step.
    counts: Vec<(u64, usize)>,
}

impl StageObserver for Picky {
    fn step_done(&mut self, _: &Model, state: &State, info: &StepInfo) -> ObserverResult<Control> {
        self.counts.push((state.step, info.contacts));
        Ok(Control::Continue)
    }
    fn wants_contacts(&self, _: &State, _: usize) -> bool {
        true
    }
    fn may_want_contacts(&self, step: u64, _: f64, _: usize) -> bool {
        step.is_multiple_of(self.every)
    }
    fn contacts(
        &mut self,
        _: &Model,
        state: &State,
        records: &[flem::contact::ContactRecord],
    ) -> ObserverResult<()> {
        self.offered.push((state.step, records.len()));
        Ok(())
    }
}

/// Runs the block on its base for 300 steps with a `Picky` observer; returns it and the
/// state's bits.
fn settle_picky(every: u64) -> (Picky, Vec<u64>) {
    let text = SCENARIO
        .replace("tolerance = 1e-8", "tolerance = 1e-300")
        .replace("max_steps = 200000", "max_steps = 300");
    let (_, _, mut built) = common::build(&text);
    let mut solver = Solver::new(&built.model, Par::Seq);
    let mut picky = Picky {
        every,
        offered: Vec::new(),
        counts: Vec::new(),
    };
    let plan = built.stages[0].clone();
    run_stage(
        0,
        &plan,
        &mut built.model,
        &mut built.state,
        &mut solver,
        &mut picky,
        None,
    )
    .unwrap();
    let bits = common::state_bits(&built.model, &built.state);
    (picky, bits)
}

#[test]
fn steps_whose_contacts_nobody_expects_keep_none_and_change_nothing() {
    let (all, bits_all) = settle_picky(1);
    let (some, bits_some) = settle_picky(7);
    assert_eq!(all.counts.len(), 300);
    assert_eq!(all.counts, some.counts, "the contact counts of every step");
    // The block starts a gap above its base and lands on it.
    let touching = all.counts.iter().filter(|c| c.1 > 0).count();
    assert!(touching > 100, "{touching} of 300 steps in contact");
    assert!(bits_all == bits_some, "the runs differ");
    // Offered at the stage's start (step 0) and after every step, or only at the steps
    // the observer expected, each with all of that step's contacts.
    assert_eq!(all.offered[0].0, 0);
    let count_at = |step: u64| all.counts.iter().find(|c| c.0 == step).map_or(0, |c| c.1);
    let offers = |every: u64| {
        let mut v = vec![all.offered[0]];
        v.extend(
            (1..=300u64)
                .filter(|s| s % every == 0)
                .map(|s| (s, count_at(s))),
        );
        v
    };
    assert_eq!(all.offered, offers(1));
    assert_eq!(some.offered, offers(7));
}
