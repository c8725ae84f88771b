//! With the `libsumo` feature, compiles the C++ shim against `$SUMO_HOME/include` and links
//! `libsumocpp` from `$SUMO_HOME/lib64` (with an rpath there: libsumocpp finds its own libraries).

fn main() {
    println!("cargo:rerun-if-changed=shim/libsumo_shim.cpp");
    println!("cargo:rerun-if-env-changed=SUMO_HOME");
    #[cfg(feature = "libsumo")]
    shim::build();
}

#[cfg(feature = "libsumo")]
mod shim {
    pub fn build() {
        let Some(home) = std::env::var_os("SUMO_HOME").map(std::path::PathBuf::from) else {
            panic!(
                "the `libsumo` feature needs SUMO_HOME (pip install eclipse-sumo==1.28.0; \
                 SUMO_HOME=$(python -c 'import sumo; print(sumo.SUMO_HOME)'))"
            );
        };
        cc::Build::new()
            .cpp(true)
            .std("c++17")
            .include(home.join("include"))
            .file("shim/libsumo_shim.cpp")
            .warnings(false)
            .compile("bumpyield_libsumo_shim");
        let lib = home.join("lib64");
        println!("cargo:rustc-link-search=native={}", lib.display());
        println!("cargo:rustc-link-lib=dylib=sumocpp");
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    }
}
