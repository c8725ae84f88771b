//! The FFI to the C++ shim of `shim/libsumo_shim.cpp` (feature `libsumo`): the only module
//! of the crate with `unsafe` code. libsumo is a singleton and not thread-safe: one simulation
//! per process at a time, which a process-wide lock enforces.
#![allow(unsafe_code)] // the FFI calls into the shim, each checked below

use crate::error::{BridgeError, Result};
use crate::stepping::{vtype_with_defaults, StepData, Stepper};
use crate::traci::LoopVehicle;
use crate::vtypes::VType;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::sync::{Mutex, MutexGuard};

/// A vehicle record of one loop: (loop index, id, length, entry time, leave time, vType id).
type VehicleCallback =
    extern "C" fn(*mut c_void, c_int, *const c_char, f64, f64, f64, *const c_char);

extern "C" {
    fn bs_load(argv: *const *const c_char, argc: c_int, err: *mut c_char, errlen: c_int) -> c_int;
    fn bs_set_loops(ids: *const *const c_char, n: c_int, err: *mut c_char, errlen: c_int) -> c_int;
    fn bs_delta_t(out: *mut f64, err: *mut c_char, errlen: c_int) -> c_int;
    fn bs_step_loops(
        cb: VehicleCallback,
        ctx: *mut c_void,
        time: *mut f64,
        min_expected: *mut c_int,
        err: *mut c_char,
        errlen: c_int,
    ) -> c_int;
    fn bs_vehicle_speed(
        vehicle: *const c_char,
        out: *mut f64,
        err: *mut c_char,
        errlen: c_int,
    ) -> c_int;
    fn bs_vtype(
        vtype: *const c_char,
        vclass: *mut c_char,
        vclasslen: c_int,
        mass: *mut f64,
        length: *mut f64,
        err: *mut c_char,
        errlen: c_int,
    ) -> c_int;
    fn bs_close(err: *mut c_char, errlen: c_int) -> c_int;
}

static ONE_SIMULATION: Mutex<()> = Mutex::new(());
const ERR_LEN: usize = 1024;

/// Calls the shim with an error buffer; a non-zero return becomes the message it wrote.
fn call(what: &'static str, f: impl FnOnce(*mut c_char, c_int) -> c_int) -> Result<()> {
    let mut err = [0 as c_char; ERR_LEN];
    if f(err.as_mut_ptr(), ERR_LEN as c_int) == 0 {
        return Ok(());
    }
    // SAFETY: the shim always writes a NUL-terminated message within ERR_LEN on failure.
    let message = unsafe { CStr::from_ptr(err.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    Err(BridgeError::Libsumo {
        call: what,
        message,
    })
}

fn c_string(s: &str) -> Result<CString> {
    CString::new(s).map_err(|_| BridgeError::NulByte { text: s.into() })
}

/// A loaded libsumo simulation, closed when dropped.
pub struct Libsumo {
    /// The loops read after every step, as the shim indexes them.
    loops: Vec<String>,
    _only_one: MutexGuard<'static, ()>,
}

impl Libsumo {
    /// Loads SUMO with `args` (as on SUMO's command line, without the program name).
    pub fn load(args: &[String], loops: &[String]) -> Result<Self> {
        let guard = ONE_SIMULATION.lock().unwrap_or_else(|p| p.into_inner());
        let all: Vec<CString> = args.iter().map(|a| c_string(a)).collect::<Result<_>>()?;
        let pointers: Vec<*const c_char> = all.iter().map(|a| a.as_ptr()).collect();
        // SAFETY: `pointers` holds `all.len()` valid C strings that outlive the call.
        call("load", |e, n| unsafe {
            bs_load(pointers.as_ptr(), pointers.len() as c_int, e, n)
        })?;
        let ids: Vec<CString> = loops.iter().map(|l| c_string(l)).collect::<Result<_>>()?;
        let pointers: Vec<*const c_char> = ids.iter().map(|a| a.as_ptr()).collect();
        // SAFETY: `pointers` holds `ids.len()` valid C strings that outlive the call (the shim
        // copies them).
        call("loops", |e, n| unsafe {
            bs_set_loops(pointers.as_ptr(), pointers.len() as c_int, e, n)
        })?;
        Ok(Self {
            loops: loops.to_vec(),
            _only_one: guard,
        })
    }
}

impl Drop for Libsumo {
    fn drop(&mut self) {
        // SAFETY: no arguments; errors on close are of no use here.
        let _ = call("close", |e, n| unsafe { bs_close(e, n) });
    }
}

extern "C" fn push_vehicle(
    ctx: *mut c_void,
    loop_index: c_int,
    id: *const c_char,
    length: f64,
    entry: f64,
    leave: f64,
    vtype: *const c_char,
) {
    // SAFETY: `ctx` is the `Vec<(usize, LoopVehicle)>` passed by `step` below; the strings
    // are valid C strings for the duration of the callback.
    let (list, id, vtype) = unsafe {
        (
            &mut *(ctx as *mut Vec<(usize, LoopVehicle)>),
            CStr::from_ptr(id),
            CStr::from_ptr(vtype),
        )
    };
    list.push((
        loop_index as usize,
        LoopVehicle {
            id: id.to_string_lossy().into_owned(),
            length_m: length,
            entry_s: entry,
            leave_s: leave,
            vtype: vtype.to_string_lossy().into_owned(),
        },
    ));
}

impl Stepper for Libsumo {
    fn delta_t(&mut self) -> Result<f64> {
        let mut out = 0.0;
        // SAFETY: `out` is a valid f64 for the shim to write.
        call("getDeltaT", |e, n| unsafe { bs_delta_t(&mut out, e, n) })?;
        Ok(out)
    }

    fn step(&mut self) -> Result<StepData> {
        let mut data = StepData::default();
        let mut records: Vec<(usize, LoopVehicle)> = Vec::new();
        let ctx = &mut records as *mut Vec<(usize, LoopVehicle)> as *mut c_void;
        // SAFETY: `ctx` points to `records`, alive across the call; valid out-pointers.
        call("step", |e, n| unsafe {
            bs_step_loops(
                push_vehicle,
                ctx,
                &mut data.time,
                &mut data.min_expected,
                e,
                n,
            )
        })?;
        for (index, vehicle) in records {
            let id = &self.loops[index];
            match data.loops.iter_mut().find(|(l, _)| l == id) {
                Some((_, list)) => list.push(vehicle),
                None => data.loops.push((id.clone(), vec![vehicle])),
            }
        }
        Ok(data)
    }

    fn vehicle_speed(&mut self, id: &str) -> Result<f64> {
        let id = c_string(id)?;
        let mut out = 0.0;
        // SAFETY: a valid C string and out-pointer.
        call("getSpeed", |e, n| unsafe {
            bs_vehicle_speed(id.as_ptr(), &mut out, e, n)
        })?;
        Ok(out)
    }

    fn vtype(&mut self, id: &str) -> Result<VType> {
        let c_id = c_string(id)?;
        let mut class = vec![0 as c_char; 64];
        let (mut mass, mut length) = (0.0, 0.0);
        // SAFETY: valid C string, a 64-byte buffer the shim NUL-terminates, valid out-pointers.
        call("VehicleType", |e, n| unsafe {
            bs_vtype(
                c_id.as_ptr(),
                class.as_mut_ptr(),
                class.len() as c_int,
                &mut mass,
                &mut length,
                e,
                n,
            )
        })?;
        // SAFETY: the shim wrote a NUL-terminated string into `class`.
        let vclass = unsafe { CStr::from_ptr(class.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        Ok(vtype_with_defaults(id, vclass, mass, length))
    }
}
