//! Quick throughput probe of the elastic step (element-steps per second); the criterion
//! benches in the workspace root are the reference measurement.
use flem_core::*;
use std::time::Instant;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let steps: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let mut points = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            points.push([i as f64, j as f64]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut elements = Vec::new();
    for j in 0..n {
        for i in 0..n {
            elements.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mat = Material::Elastic(ElasticParams {
        density: 2000.0,
        young: 1e8,
        poisson: 0.3,
    });
    let mut model = Model::new(&points, &elements, vec![0; elements.len()], vec![mat]).unwrap();
    model.gravity = [0.0, -9.81];
    let conds: Vec<_> = (0..model.nodes.len())
        .filter(|&en| model.nodes.reference[en][1] == 0.0)
        .map(|en| NodeCondition {
            node: en as u32,
            kind: [DofKind::Fixed; 2],
            velocity: [0.0; 2],
            curve: None,
        })
        .collect();
    model.set_stage_loads(conds, vec![], vec![]).unwrap();
    let mut state = State::at_rest(&model);
    let (dtc, _) = critical_time_step(&model, &state);
    for par in [Par::Seq, Par::Rayon] {
        let mut solver = Solver::new(&model, par);
        solver.prepare(&model, &mut state).unwrap();
        let params = StepParams {
            dt: 0.5 * dtc,
            local_damping: 0.8,
            viscous_alpha: 0.0,
            track_unbalanced: false,
        };
        let mut times = Vec::new();
        for _ in 0..3 {
            let t = Instant::now();
            for _ in 0..steps {
                solver.step(&model, &mut state, &params).unwrap();
            }
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let rate = (elements.len() * steps) as f64 / times[1];
        println!(
            "{par:?}: {} elements, {:.2} M element-steps/s (median of 3)",
            elements.len(),
            rate / 1e6
        );
    }
}
