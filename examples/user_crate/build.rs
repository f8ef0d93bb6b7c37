//! Generates the controller of `robots/my_arm.toml` into `$OUT_DIR/arcgen/my_arm/` (re-run by
//! cargo when the robot file changes); `src/main.rs` includes it with `include_robot!`.

fn main() {
    if let Err(e) = arcgen_codegen::Builder::new().robot("robots/my_arm.toml").grains(&["coarse"]).compile() {
        // The message names the file, line:column, field and reason, e.g.
        // `robots/my_arm.toml:14:8: links[1].mass: mass -2 is negative`.
        println!("cargo::error={e}");
    }
}
