//! Every shader's SPIR-V passes spirv-val for Vulkan 1.3.

use std::process::Command;

#[test]
fn every_shader_passes_spirv_val() {
    let all = loupe_engine::render::shaders::ALL;
    assert!(all.len() >= 4, "expected the pre-pass and raycast shaders, found {all:?}");
    for (name, path) in all {
        let out = Command::new("spirv-val")
            .args(["--target-env", "vulkan1.3", path])
            .output()
            .expect("spirv-val (Debian: spirv-tools) must be installed");
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    }
}
