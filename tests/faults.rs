//! The fleet across a faulty radio link: the world and the vehicles on a host of their own
//! (`launch --lake-host`, a private network namespace), the estimator and coordinator on the
//! shore, and a relay between them that loses, repeats, reorders and partitions.
//!
//! Domain ids 220…229 (their RTPS ports sit above the kernel's ephemeral range, so no
//! socket of another test can take one by chance).
#![allow(clippy::unwrap_used)]
use std::process::Command;

use serde_json::Value;

/// A wall-time fleet on the pond across the link `link`, for `duration_s`; returns the
/// report and stdout, or `None` where no network namespace can be made (not root).
fn across_the_link(domain: u16, duration_s: u32, link: &[&str]) -> Option<(Value, String)> {
    if hetpatrol_radio::Host::new("probe").is_err() {
        eprintln!("skipped: a lake host needs a private network namespace (root)");
        return None;
    }
    let (pond, starts) = crate::util::pond(&[0.15, 0.35, 0.55, 0.75, 0.5]);
    let dir = crate::util::tmp_dir("link");
    let report = dir.join("report.json");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hetpatrol"));
    cmd.args([
        "launch",
        "--processes",
        "--lake-host",
        "--wall-time",
        "--quiet",
    ])
    .args(["--estimator", "miopic", "--domain", &domain.to_string()])
    .args(["--duration", &duration_s.to_string()])
    .arg("--report")
    .arg(&report)
    .arg("--csv")
    .arg(dir.join("link.csv"))
    .arg("--png")
    .arg(dir.join("link.png"));
    for l in link {
        cmd.args(["--link", l]);
    }
    for o in crate::util::pond_params(&pond, &starts[..4], &starts[4..])
        .into_iter()
        .chain(["vehicle_timeout_s:=2.0".to_owned()])
    {
        cmd.args(["-p", &o]);
    }
    let out = cmd.env("HETPATROL_LOG", "warn").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "launch failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    r["csv"] = Value::from(dir.join("link.csv").display().to_string());
    Some((r, stdout))
}

#[test]
fn nothing_is_lost_across_loss_duplication_reordering_and_a_30_s_partition() {
    // 8 s clean while the fleet finds itself; 17 s of 30% loss with 5% duplicates and 5%
    // reordering; a 30 s partition; 20 s healed and clean.
    let Some((r, stdout)) = across_the_link(
        220,
        75,
        &["8:loss=0.3,dup=0.05,reorder=0.05", "25:down", "55:up,clear"],
    ) else {
        return;
    };
    let link = &r["link"];
    let n = |k: &str| link[k].as_u64().unwrap();
    // The faults happened.
    assert!(n("lost") > 100, "{stdout}");
    assert!(n("blocked") > 100, "{stdout}");
    assert!(n("duplicated") > 10 && n("reordered") > 10, "{stdout}");
    // Every sample and snapshot the world published reached the estimator, once.
    let d = &r["delivery"];
    assert!(d.is_object(), "no delivery account: {stdout}");
    assert_eq!(d["missing"].as_u64(), Some(0), "{stdout}");
    let lines = d["lines"].as_array().unwrap();
    assert_eq!(lines.len(), 5, "4 ASVs and a drone: {stdout}");
    for l in lines {
        // 75 s at one sample per 2.5 s cell: about 30 per ASV; the drone snaps more often.
        assert!(l["published"].as_u64().unwrap() >= 20, "{l}");
    }
    // The partition cut the vehicles off: the shore counted none online during it.
    let csv = std::fs::read_to_string(r["csv"].as_str().unwrap()).unwrap();
    let (down, up) = (unix_of(&stdout, "25.0"), unix_of(&stdout, "55.0"));
    let cut: Vec<u32> = online_between(&csv, down + 4.0, up)
        .into_iter()
        .map(|(a, _)| a)
        .collect();
    assert!(!cut.is_empty() && cut.iter().all(|&a| a == 0), "{cut:?}");
    // After the heal every vehicle is back within a bounded time.
    let rec = r["recoveries"].as_array().unwrap();
    assert_eq!(rec.len(), 1, "{stdout}");
    let after = rec[0]["recovered_after_s"].as_f64();
    assert!(
        after.is_some_and(|s| s < 15.0),
        "recovery {after:?}: {stdout}"
    );
    println!("{stdout}");
}

/// The unix time of the link change at `at` seconds, from the launcher's
/// `link 25.0 s (unix 1797530146.216): down` line.
fn unix_of(stdout: &str, at: &str) -> f64 {
    let prefix = format!("link {at} s (unix ");
    let l = stdout
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no change at {at} s: {stdout}"));
    l[prefix.len()..]
        .split(')')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// `(asvs_online, drones_online)` of the CSV rows stamped in `a..b` (unix seconds).
fn online_between(csv: &str, a: f64, b: f64) -> Vec<(u32, u32)> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, asvs, drones) = (col("stamp_s"), col("asvs_online"), col("drones_online"));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| (a..b).contains(&f[t].parse::<f64>().unwrap()))
        .map(|f| (f[asvs].parse().unwrap(), f[drones].parse().unwrap()))
        .collect()
}

#[test]
fn a_killed_drone_and_world_are_restarted_and_the_fleet_goes_on() {
    // kill -9 the drone's node at 10 s and the world at 20 s of a 40 s wall-time mission,
    // each restarted after 2 s: the drone is counted again, samples flow again from the
    // restarted world, and the mission still ends on time.
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let (pond, starts) = crate::util::pond(&[0.15, 0.35, 0.55, 0.75, 0.5]);
    let dir = crate::util::tmp_dir("restart");
    let csv = dir.join("restart.csv");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hetpatrol"));
    cmd.args(["launch", "--processes", "--respawn", "--respawn-delay", "2"])
        .args([
            "--wall-time",
            "--duration",
            "40",
            "--estimator",
            "miopic",
            "--quiet",
        ])
        .args(["--domain", "221", "--csv"])
        .arg(&csv)
        .arg("--png")
        .arg(dir.join("restart.png"));
    for o in crate::util::pond_params(&pond, &starts[..4], &starts[4..])
        .into_iter()
        .chain(["vehicle_timeout_s:=2.0".to_owned()])
    {
        cmd.args(["-p", &o]);
    }
    let t0 = std::time::Instant::now();
    let mut launch = cmd
        .env("HETPATROL_LOG", "warn")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = BufReader::new(launch.stdout.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for l in out.lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    let mut lines = Vec::new();
    let pid_of = |node: &str, lines: &mut Vec<String>| -> u32 {
        loop {
            if let Some(p) = lines.iter().rev().find_map(|l: &String| {
                let f: Vec<&str> = l.split_whitespace().collect();
                (f.len() >= 5 && format!("{} {}", f[1], f[2]) == node && f[3] == "pid")
                    .then(|| f[4].parse().unwrap())
            }) {
                return p;
            }
            lines.push(rx.recv().unwrap());
        }
    };
    let kill = |node: &str, at_s: f64, lines: &mut Vec<String>| -> f64 {
        let pid = pid_of(node, lines);
        while t0.elapsed().as_secs_f64() < at_s {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let ok = Command::new("kill")
            .args(["-9", &pid.to_string()])
            .status()
            .unwrap();
        assert!(ok.success(), "kill -9 {pid} ({node})");
        hetpatrol_shell::wall_stamp().as_secs_f64()
    };
    let drone_killed = kill("/drone_0 drone_camera", 10.0, &mut lines);
    let world_killed = kill("/ world_sim", 20.0, &mut lines);
    let status = launch.wait().unwrap();
    let wall = t0.elapsed().as_secs_f64();
    reader.join().unwrap();
    lines.extend(rx.try_iter());
    assert!(status.success(), "{lines:?}");
    for node in ["/drone_0 drone_camera", "/ world_sim"] {
        assert!(
            lines
                .iter()
                .any(|l| l.contains(node) && l.contains("(restart 1)")),
            "{node} was not restarted: {lines:?}"
        );
    }
    // The restarted world ran what was left of the 40 s, not 40 s more.
    assert!(wall < 40.0 + 15.0, "{wall} s");
    let text = std::fs::read_to_string(&csv).unwrap();
    let online = online_between(&text, drone_killed + 2.0 + 4.0, world_killed);
    assert!(
        !online.is_empty() && online.iter().all(|&(a, d)| (a, d) == (4, 1)),
        "the drone is back: {online:?}"
    );
    // Samples flow again from the restarted world: ASV idleness falls somewhere after it.
    let idleness = column_between(
        &text,
        "mean_asv_idleness",
        world_killed + 2.0,
        world_killed + 15.0,
    );
    assert!(
        idleness.windows(2).any(|w| w[1] < w[0]),
        "no sample after the world's restart: {idleness:?}"
    );
}

/// Column `name` of the CSV rows stamped in `a..b` (unix seconds).
fn column_between(csv: &str, name: &str, a: f64, b: f64) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, c) = (col("stamp_s"), col(name));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| (a..b).contains(&f[t].parse::<f64>().unwrap()))
        .map(|f| f[c].parse().unwrap())
        .collect()
}
