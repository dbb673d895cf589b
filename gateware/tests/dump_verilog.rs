//! Writes the Verilog of a build for manual runs of the EDA tools:
//! `GW_DUMP=/tmp/x.v N=8 cargo test -p lighthouse-gateware --test dump_verilog -- --ignored`
//! (`SELF_TEST=key1` or `SELF_TEST=always` for a `--self-test` build).

#[test]
#[ignore = "manual helper"]
fn dump() {
    let path = std::env::var("GW_DUMP").unwrap_or_else(|_| "/tmp/lighthouse_capture.v".into());
    let n = std::env::var("N").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    let mut p = lighthouse_gateware::GatewareParams::with_sensors(n);
    p.self_test = match std::env::var("SELF_TEST").as_deref() {
        Ok("key1") => lighthouse_gateware::SelfTestMode::Key1,
        Ok("always") => lighthouse_gateware::SelfTestMode::Always,
        _ => lighthouse_gateware::SelfTestMode::Off,
    };
    std::fs::write(&path, lighthouse_gateware::verilog(&p).unwrap()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(&format!("input wire [{}:0] sensors", n - 1)));
}
