//! Interrupts: Ctrl-C and SIGTERM set a [`Cancel`] token that the stages poll (the batch between
//! crossings, the SUMO runs while they step), so every SUMO child is ended and every temporary
//! folder removed before the program exits with 130. A second interrupt exits at once, after
//! removing the temporary folders registered here.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub use sumo_bridge::Cancel;

/// Temporary folders to remove if the program must exit at once.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

pub fn register_temporary(path: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.push(path.to_path_buf());
    }
}

pub fn unregister_temporary(path: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.retain(|p| p != path);
    }
}

/// Installs the handler: the first interrupt cancels `cancel`, the second removes the
/// registered temporaries and exits with 130.
pub fn on_interrupt(cancel: &Cancel) {
    let cancel = cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if cancel.is_cancelled() {
            if let Ok(list) = TEMPORARIES.lock() {
                for path in list.iter() {
                    let _ = std::fs::remove_dir_all(path);
                }
            }
            std::process::exit(130);
        }
        crate::note!("bumpyield: interrupted, stopping (interrupt again to quit at once)");
        cancel.cancel();
    });
}
