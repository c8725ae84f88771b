//! Interrupts: Ctrl-C and SIGTERM set a [`Cancel`] token that the stages poll (the batch between
//! crossings, the SUMO runs while they step), so every SUMO child is ended and every temporary
//! folder removed before the program exits with 130. A second interrupt exits at once, after
//! removing the temporary folders registered here, and so does the program when it has not
//! stopped by itself within [`GRACE`] of the first (a stage blocked in a system call, say): the
//! previous output set is untouched either way, since only a finished set is swapped in.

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

/// How long the program may take to stop by itself after the first interrupt (keeping what it
/// computed in `DIR.partial`); past it, it quits as a second interrupt makes it.
pub const GRACE: std::time::Duration = std::time::Duration::from_secs(1);

/// Removes the registered temporaries and exits with 130.
fn quit_now() -> ! {
    if let Ok(list) = TEMPORARIES.lock() {
        for path in list.iter() {
            let _ = std::fs::remove_dir_all(path);
        }
    }
    std::process::exit(130);
}

/// Installs the handler: the first interrupt cancels `cancel` and gives the program [`GRACE`]
/// to stop; the second, or the end of the grace, quits at once.
pub fn on_interrupt(cancel: &Cancel) {
    let cancel = cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if cancel.is_cancelled() {
            quit_now();
        }
        crate::note!("bumpyield: interrupted, stopping (interrupt again to quit at once)");
        cancel.cancel();
        std::thread::spawn(|| {
            std::thread::sleep(GRACE);
            crate::note!(
                "bumpyield: not stopped {} s after the interrupt: quitting without keeping what was computed",
                GRACE.as_secs()
            );
            quit_now();
        });
    });
}
