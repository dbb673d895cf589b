//! `lighthouse gateware`: the project it writes, and the parameters it refuses.

use std::process::Command;

fn lighthouse(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lighthouse"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn writes_a_complete_quartus_project() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("de0");
    let o = lighthouse(&["gateware", "--sensors", "8", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = lighthouse_gateware::PROJECT;
    for ext in ["v", "qpf", "qsf", "sdc"] {
        let p = out.join(format!("{name}.{ext}"));
        assert!(p.is_file(), "missing {}", p.display());
    }
    let qsf = std::fs::read_to_string(out.join(format!("{name}.qsf"))).unwrap();
    assert!(qsf.contains("EP4CE22F17C6"));
    assert!(qsf.contains("TOP_LEVEL_ENTITY"));
    assert!(qsf.contains("3.3-V LVTTL"));
    // Every sensor input has a pin.
    for k in 0..8 {
        assert!(
            qsf.contains(&format!("sensors[{k}]")),
            "sensors[{k}] not assigned"
        );
    }
    let sdc = std::fs::read_to_string(out.join(format!("{name}.sdc"))).unwrap();
    assert!(sdc.contains("create_clock") && sdc.contains("20"));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("quartus_sh --flow compile"));
    // No temporary files left behind.
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.contains("partial") && !n.starts_with('.'), "left {n}");
    }
}

#[test]
fn impossible_parameters_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    for args in [
        vec!["--sensors", "0"],
        vec!["--sensors", "33"],
        // 50 MHz / 3 Mbaud = 16.7: the nearest divisor is 2 % off.
        vec!["--sensors", "4", "--baud", "3000000"],
    ] {
        let mut a = vec!["gateware"];
        a.extend(&args);
        a.extend(["--out", out.to_str().unwrap()]);
        let o = lighthouse(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?} left an output directory");
    }
}

#[test]
fn self_test_builds_add_key1_and_the_generator() {
    let dir = tempfile::tempdir().unwrap();
    let name = lighthouse_gateware::PROJECT;
    let plain = dir.path().join("plain");
    let o = lighthouse(&["gateware", "--sensors", "4", "--out", plain.to_str().unwrap()]);
    assert!(o.status.success());
    let plain_v = std::fs::read_to_string(plain.join(format!("{name}.v"))).unwrap();
    assert!(!plain_v.contains("key1_n"));
    for (flag, note) in [
        ("--self-test", "while KEY1 (key1_n) is held"),
        ("--self-test=key1", "while KEY1 (key1_n) is held"),
        ("--self-test=always", "always on"),
    ] {
        let out = dir.path().join(flag.trim_start_matches('-').replace('=', "_"));
        let o = lighthouse(&["gateware", "--sensors", "4", flag, "--out", out.to_str().unwrap()]);
        assert!(
            o.status.success(),
            "{flag}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("self-test:"),
            "{flag}"
        );
        let v = std::fs::read_to_string(out.join(format!("{name}.v"))).unwrap();
        assert!(v.lines().next().unwrap().contains(note), "{flag}");
        assert!(
            v.contains("input wire key1_n,") && v.contains("module top$generator("),
            "{flag}"
        );
        let qsf = std::fs::read_to_string(out.join(format!("{name}.qsf"))).unwrap();
        assert!(qsf.contains("PIN_E1 -to key1_n"), "{flag}");
    }
    let o = lighthouse(&[
        "gateware",
        "--sensors",
        "4",
        "--self-test=sometimes",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ") && err.trim_end().lines().count() == 1,
        "{err}"
    );
}
