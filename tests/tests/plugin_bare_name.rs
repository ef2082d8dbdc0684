//! `handopt plugins check NAME` with a bare file name in the current
//! directory: dlopen would search the library path.

use handopt_tests::*;

#[test]
fn plugins_check_loads_a_bare_file_name_from_the_current_directory() {
    // `cli` runs in-process and this test changes the current directory:
    // it has a test binary of its own, so no other test sees the change.
    let lib = format!(
        "{}handopt_stiffness_volume{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let deps = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let src = [deps.join(&lib), deps.parent().unwrap().join(&lib)]
        .into_iter()
        .find(|p| p.exists())
        .expect("the example plugin beside the tests");
    let dir = temp_dir("bare-plugin");
    std::fs::copy(&src, dir.join(&lib)).unwrap();
    let prev = std::env::current_dir().unwrap();
    std::env::set_current_dir(&dir).unwrap();
    let r = cli(&["plugins", "check", &lib]);
    std::env::set_current_dir(prev).unwrap();
    assert_eq!(r.0, 0, "{}{}", r.1, r.2);
    assert!(r.1.contains("stiffness_volume"), "{}", r.1);
}
