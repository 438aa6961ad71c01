//! Creating the file: the initial contents built in memory and renamed into
//! place, and the checks that the path can take it.

use std::io::Write as _;
use std::path::Path;

use hdf5_pure::{AttrValue, FileAccessProperties, FileBuilder, FileLocking, MaxExtent, SyncPolicy};

use super::options::WriterOptions;
use super::values::field_dataset;
use crate::output::names::tmp_path;
use crate::output::{FileHeader, MeshData, FORMAT_NAME, FORMAT_VERSION};

/// Chunk length of `/time` and `/step`.
const INDEX_CHUNK: u64 = 256;

/// Fails with a readable reason if the folder of `path` is missing or not a
/// folder.
pub(super) fn check_parent_dir(path: &Path) -> Result<(), String> {
    if path.file_name().is_none() {
        return Err("the path has no file name".into());
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(format!("`{}` is not a directory", dir.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(format!("directory `{}` does not exist", dir.display()))
        }
        Err(e) => Err(format!("cannot access directory `{}`: {e}", dir.display())),
    }
}

/// Refuses to replace a file another writer holds open: its run would lose
/// its output. (A live [`H5Writer`](super::H5Writer) holds a shared advisory
/// lock, see [`hold_run_lock`]; so does the reference HDF5 library's reader
/// while it has the file open.)
pub(super) fn check_not_being_written(path: &Path) -> Result<(), String> {
    let Ok(file) = std::fs::File::open(path) else {
        return Ok(()); // absent (or unreadable: the rename will tell)
    };
    match file.try_lock() {
        Ok(()) => {
            let _ = file.unlock();
            Ok(())
        }
        Err(std::fs::TryLockError::WouldBlock) => Err(
            "the file is open in another process (it is locked: a run writing it, or a \
             reader such as h5py or ParaView); choose another output path, or stop that run \
             or close that reader"
                .into(),
        ),
        // No locking on this filesystem: nothing to check.
        Err(std::fs::TryLockError::Error(_)) => Ok(()),
    }
}

/// The writer's session takes no OS lock of its own: `hdf5-pure`'s would be an
/// exclusive `flock` held for the whole run, which makes the reference HDF5
/// library's readers (h5py, ParaView), which take a shared one, fail to open the
/// file while it is written. The run's claim on the file is [`hold_run_lock`]'s
/// shared lock instead. (`HDF5_USE_FILE_LOCKING` in the environment still
/// overrides this, as in the reference library.)
pub(super) fn access_properties(options: &WriterOptions) -> FileAccessProperties {
    let sync = if options.sync_each_frame {
        SyncPolicy::Always
    } else {
        SyncPolicy::OnClose
    };
    FileAccessProperties::new()
        .with_sync_policy(sync)
        .with_locking(FileLocking::Disabled)
}

/// A handle on `path` holding a shared advisory lock (`flock(LOCK_SH)`) for the
/// run: readers that lock (h5py, ParaView) take shared locks too and open the
/// file, while another writer, which needs an exclusive one, is refused (see
/// [`check_not_being_written`]). `None` where the lock cannot be taken (a
/// filesystem without locks, or `HDF5_USE_FILE_LOCKING=TRUE` having made the
/// session lock exclusively itself); the run goes on without it.
pub(super) fn hold_run_lock(path: &Path) -> Option<std::fs::File> {
    let file = std::fs::File::open(path).ok()?;
    file.try_lock_shared().ok()?;
    Some(file)
}

/// The initial file: root attributes, `/mesh`, empty `/frames`, `/time` and
/// `/step`.
pub(super) fn build_initial_file(
    header: &FileHeader,
    mesh: &MeshData<'_>,
    n_elements: usize,
) -> Result<Vec<u8>, hdf5_pure::Error> {
    let mut b = FileBuilder::new();
    b.set_attr("format", AttrValue::String(FORMAT_NAME.into()));
    b.set_attr("format_version", AttrValue::I64(FORMAT_VERSION));
    b.set_attr(
        "flem_version",
        AttrValue::String(header.flem_version.clone()),
    );
    b.set_attr("scenario", AttrValue::String(header.scenario.clone()));

    let mut g = b.create_group("mesh");
    g.create_dataset("element_nodes")
        .with_u32_data(mesh.element_nodes)
        .with_shape(&[n_elements as u64, 4]);
    g.create_dataset("junction").with_u32_data(mesh.junction);
    g.create_dataset("reference_position")
        .with_f64_data(mesh.reference_position)
        .with_shape(&[mesh.junction.len() as u64, 2]);
    g.create_dataset("material").with_u32_data(mesh.material);
    for field in mesh.extra {
        field_dataset(g.create_dataset(field.name), field);
    }
    b.add_group(g.finish());

    let frames = b.create_group("frames");
    b.add_group(frames.finish());

    b.create_dataset("time")
        .with_f64_data(&[])
        .with_shape(&[0])
        .with_maxshape(&[MaxExtent::Unlimited])
        .with_chunks(&[INDEX_CHUNK]);
    b.create_dataset("step")
        .with_u64_data(&[])
        .with_shape(&[0])
        .with_maxshape(&[MaxExtent::Unlimited])
        .with_chunks(&[INDEX_CHUNK]);
    b.finish()
}

/// Writes `bytes` to `<path>.tmp`, optionally `fsync`s it, and renames it to
/// `path`.
pub(super) fn write_file_atomically(path: &Path, bytes: &[u8], sync: bool) -> std::io::Result<()> {
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    if sync {
        if let Some(dir) = path.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            // Makes the rename durable; not every filesystem supports it.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
    }
    Ok(())
}
