// A small extern "C" face of libsumo for the Rust bridge (feature `libsumo`). libsumo's API is
// C++ (static members taking std::vector<std::string>); every call here catches every C++
// exception and returns -1 with the message in `err`, so no exception unwinds into Rust.
#include <libsumo/libsumo.h>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

namespace {
void put(char* out, int len, const std::string& text) {
    if (out == nullptr || len <= 0) {
        return;
    }
    std::strncpy(out, text.c_str(), static_cast<size_t>(len) - 1);
    out[len - 1] = '\0';
}

template <typename F>
int guarded(char* err, int errlen, F f) {
    try {
        f();
        return 0;
    } catch (const libsumo::TraCIException& e) {
        put(err, errlen, std::string("TraCIException: ") + e.what());
    } catch (const libsumo::FatalTraCIError& e) {
        put(err, errlen, std::string("FatalTraCIError: ") + e.what());
    } catch (const std::exception& e) {
        put(err, errlen, e.what());
    } catch (...) {
        put(err, errlen, "unknown C++ exception");
    }
    return -1;
}

// The induction loops that bs_step_loops reads, set once after loading.
std::vector<std::string> loops;
}  // namespace

extern "C" {
typedef void (*bs_vehicle_cb)(void* ctx, int loop, const char* id, double length, double entry, double leave, const char* type);

int bs_load(const char** argv, int argc, char* err, int errlen) {
    return guarded(err, errlen, [&] {
        std::vector<std::string> args(argv, argv + argc);
        libsumo::Simulation::load(args);
    });
}

int bs_set_loops(const char** ids, int n, char* err, int errlen) {
    return guarded(err, errlen, [&] { loops.assign(ids, ids + n); });
}

int bs_delta_t(double* out, char* err, int errlen) {
    return guarded(err, errlen, [&] { *out = libsumo::Simulation::getDeltaT(); });
}

// One simulation step, then its time, getMinExpectedNumber and every loop's vehicle data
// (loop index into bs_set_loops' list): one call per step rather than one per query.
int bs_step_loops(bs_vehicle_cb cb, void* ctx, double* time, int* min_expected, char* err, int errlen) {
    return guarded(err, errlen, [&] {
        libsumo::Simulation::step();
        *time = libsumo::Simulation::getTime();
        *min_expected = libsumo::Simulation::getMinExpectedNumber();
        for (size_t i = 0; i < loops.size(); ++i) {
            for (const auto& v : libsumo::InductionLoop::getVehicleData(loops[i])) {
                cb(ctx, static_cast<int>(i), v.id.c_str(), v.length, v.entryTime, v.leaveTime, v.typeID.c_str());
            }
        }
    });
}

int bs_vehicle_speed(const char* vehicle, double* out, char* err, int errlen) {
    return guarded(err, errlen, [&] { *out = libsumo::Vehicle::getSpeed(vehicle); });
}

int bs_vtype(const char* type, char* vclass, int vclasslen, double* mass, double* length, char* err, int errlen) {
    return guarded(err, errlen, [&] {
        put(vclass, vclasslen, libsumo::VehicleType::getVehicleClass(type));
        *mass = libsumo::VehicleType::getMass(type);
        *length = libsumo::VehicleType::getLength(type);
    });
}

int bs_close(char* err, int errlen) {
    return guarded(err, errlen, [] { libsumo::Simulation::close(); });
}
}
