//! Commit cost of an output frame against the frames already in the file (issue 28).
//!
//! Not a criterion bench: a frame's cost depends on the file it is appended to, so the
//! bench writes one long run and reports the median `write_frame` time in windows around
//! chosen frame counts, and their ratio to the first window, all from the same run.
//!
//! `cargo bench --bench output_commit` (defaults: 10 000 frames of a 20 x 20 element mesh
//! with flem's eight per-frame fields, no fsync, no XDMF). Environment:
//! `FLEM_BENCH_FRAMES` (frames to write), `FLEM_BENCH_SIDE` (elements per side),
//! `FLEM_BENCH_DEFAULTS=1` (the writer's default options, as `flem run` uses them: an
//! fsync per commit and the XDMF index rewritten at every frame), `FLEM_BENCH_DIR` (where
//! the file goes; the system's temporary folder by default).

use std::time::Instant;

use flem::io::output::{
    Field, FieldValues, FileHeader, FrameData, H5Writer, MeshData, WriterOptions, XdmfUpdate,
};

fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is not used here.
    let frames = env_or("FLEM_BENCH_FRAMES", 10_000).max(1);
    let side = env_or("FLEM_BENCH_SIDE", 20).max(1) as usize;
    let defaults = std::env::var("FLEM_BENCH_DEFAULTS").is_ok_and(|v| v == "1");
    let dir = std::env::var_os("FLEM_BENCH_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    let path = dir.join(format!("flem_output_commit_{}.h5", std::process::id()));

    let n_elements = side * side;
    let n_nodes = n_elements * 4;
    let element_nodes: Vec<u32> = (0..n_nodes as u32).collect();
    let junction: Vec<u32> = (0..n_nodes as u32).collect();
    let reference_position: Vec<f64> = (0..n_nodes * 2).map(|i| i as f64 * 1e-3).collect();
    let material = vec![0u32; n_elements];
    let mesh = MeshData {
        element_nodes: &element_nodes,
        junction: &junction,
        reference_position: &reference_position,
        material: &material,
        extra: &[],
    };
    let options = if defaults {
        WriterOptions::default()
    } else {
        WriterOptions {
            sync_each_frame: false,
            xdmf: XdmfUpdate::Never,
            ..WriterOptions::default()
        }
    };
    let mut writer =
        H5Writer::create_with_options(&path, &FileHeader::default(), &mesh, options).unwrap();

    let mut node2 = vec![0.0f64; n_nodes * 2];
    let cell4 = vec![1.0f64; n_elements * 4];
    let group: Vec<u32> = (0..n_nodes as u32).collect();
    let separated = vec![0u8; n_nodes];
    let plastic_state = vec![0u8; n_elements];
    let plastic_strain = vec![0.0f64; n_elements];

    let checkpoints = [1u64, 1_000, 5_000, 10_000];
    let window = 20u64;
    let mut times = Vec::with_capacity(frames as usize);
    for k in 0..frames {
        node2[0] = k as f64;
        let fields = [
            Field::node("position", 2, FieldValues::F64(&node2)),
            Field::node("displacement", 2, FieldValues::F64(&node2)),
            Field::node("velocity", 2, FieldValues::F64(&node2)),
            Field::cell("stress", 4, FieldValues::F64(&cell4)),
            Field::node("group", 1, FieldValues::U32(&group)),
            Field::node("separated", 1, FieldValues::U8(&separated)),
            Field::cell("plastic_state", 1, FieldValues::U8(&plastic_state)),
            Field::cell("plastic_strain", 1, FieldValues::F64(&plastic_strain)),
        ];
        let frame = FrameData {
            time: k as f64 * 1e-3,
            step: k * 10,
            stage: 0,
            stage_name: "main",
            fields: &fields,
            attrs: &[],
        };
        let t = Instant::now();
        writer.write_frame(&frame).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e6);
        if (k + 1) % 1000 == 0 {
            let from = (k + 1 - window) as usize;
            let mut w = times[from..].to_vec();
            eprintln!(
                "frames {:>6}: median commit {:>9.1} us",
                k + 1,
                median(&mut w)
            );
        }
    }
    writer.close().unwrap();
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_file(path.with_extension("xdmf"));

    println!(
        "output_commit: {frames} frames, {n_elements} elements, {} per frame, {}",
        format_args!(
            "{} kB",
            (n_nodes * 2 * 8 * 3 + n_elements * 8 * 5 + n_nodes * 5) / 1000
        ),
        if defaults {
            "default options (fsync, XDMF every frame)"
        } else {
            "no fsync, no XDMF"
        }
    );
    println!("file: {:.1} MB", bytes as f64 / 1e6);
    let mut first = None;
    for &c in &checkpoints {
        if c > frames {
            continue;
        }
        // Frame `c` (1-based) and its neighbours, so one slow commit does not decide.
        let from = c.saturating_sub(window / 2).max(1) - 1;
        let to = (from + window).min(frames);
        let mut w = times[from as usize..to as usize].to_vec();
        let m = median(&mut w);
        let ratio = m / *first.get_or_insert(m);
        println!("frame {c:>6}: median commit {m:>9.1} us  ({ratio:.2} x frame 1)");
    }
}
