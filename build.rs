//! With the `libsumo` feature, the binary finds libsumocpp where SUMO_HOME has it (an rpath;
//! sumo-bridge links it).

fn main() {
    println!("cargo:rerun-if-env-changed=SUMO_HOME");
    if std::env::var_os("CARGO_FEATURE_LIBSUMO").is_some() {
        if let Some(home) = std::env::var_os("SUMO_HOME") {
            println!(
                "cargo:rustc-link-arg=-Wl,-rpath,{}",
                std::path::Path::new(&home).join("lib64").display()
            );
        }
    }
}
