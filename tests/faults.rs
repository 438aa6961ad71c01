//! A numerical fault stops the step with a diagnosis naming the entity, step and time.

mod common;
use common::*;
use flem::core::{CoreError, Par, Solver, StepParams};

#[test]
fn non_finite_stress_stops_with_the_node_step_and_time() {
    let text = column_text(
        1.0,
        2.0,
        1,
        2,
        true,
        "[[stage]]\nname = \"s\"\nkind = \"dynamic\"\nduration = 1.0\n",
    );
    let (_, _, built) = build(&text);
    let (model, mut state) = (built.model, built.state);
    let mut solver = Solver::new(&model, Par::Rayon);
    solver.prepare(&model, &mut state).unwrap();
    let params = StepParams {
        dt: built.dt,
        local_damping: 0.0,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    for _ in 0..3 {
        solver.step(&model, &mut state, &params).unwrap();
    }
    // A corrupted stress (as a bad constitutive update would leave) in the top element.
    state.stress[1][0][1] = f64::NAN;
    solver.prepare(&model, &mut state).unwrap();
    let err = solver.step(&model, &mut state, &params).unwrap_err();
    match &err {
        CoreError::NonFinite {
            step,
            time,
            group,
            element_node,
        } => {
            assert_eq!(*step, 4);
            assert!((time - 4.0 * built.dt).abs() < 1e-12);
            // The group named holds a corner of the corrupted element (element 1 owns
            // element nodes 4..8) and the element node named.
            let members = model.groups.members_of(*group as usize);
            assert!(members.iter().any(|n| (4..8).contains(n)), "{members:?}");
            assert!(members.contains(element_node));
        }
        other => panic!("expected a non-finite fault, got {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("step 4") && text.contains("time step"),
        "{text}"
    );
}
