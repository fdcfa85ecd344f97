//! The fleet across a faulty radio link: the world and the vehicles on a host of their own
//! (`launch --lake-host`, a private network namespace), the estimator and coordinator on the
//! shore, and a relay between them that loses, repeats, reorders and partitions. The
//! planners are guided (greedy ASVs, the idleness-seeking drone), so the estimate and the
//! idleness maps cross the link too, and must flow to every planner again after the heal.
//!
//! A test binary of its own: cargo runs test binaries one after another, so no other test
//! loads the machine while the link is faulty. With two or three busy loops beside it on two
//! cores, RustDDS 0.15.1 now and then left one reliable stream stalled for good after the
//! loss or the partition (README, "Limits"); the shore now reads a silent stream again from
//! its publisher's history, and prints each reading that brought something. This test
//! measures the link and the fleet's recovery, not how much load the DDS stack takes.
//!
//! Domain id 220 (its RTPS ports sit above the kernel's ephemeral range, so no socket of
//! another test can take one by chance).
#![allow(clippy::unwrap_used)]

use serde_json::Value;

mod util;

use util::online_between;

/// A guided wall-time fleet on the pond across the link `link`, for `duration_s`; returns
/// the report, stdout and the log lines of the planners' map streams, or `None` where no
/// network namespace can be made (not root).
fn across_the_link(
    domain: u16,
    duration_s: u32,
    link: &[&str],
) -> Option<(Value, String, Vec<String>)> {
    if hetpatrol_radio::Host::new("probe").is_err() {
        eprintln!("skipped: a lake host needs a private network namespace (root)");
        return None;
    }
    let dir = util::tmp_dir("link");
    let report = dir.join("report.json");
    let mut cmd = util::pond_launch(domain, duration_s, &dir);
    cmd.args(util::PROCESSES_QUICK_TIMEOUT)
        .arg("--lake-host")
        .arg("--report")
        .arg(&report)
        .args([
            "-p",
            "asv:planner:=greedy",
            "-p",
            "drone_camera:planner:=idleness",
        ]);
    for l in link {
        cmd.args(["--link", l]);
    }
    let out = cmd
        .env(
            "HETPATROL_LOG",
            "warn,hetpatrol_shell::history=info,hetpatrol_shell::latest=info",
        )
        // Plain log lines, whose fields the test reads.
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "launch failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    r["csv"] = Value::from(dir.join("run.csv").display().to_string());
    // What the shore and the planners read again from a publisher's history (a stalled
    // stream, or a live one slower than the new reading across the faulty link), and the
    // planners' map streams that fell silent and came back.
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut maps = Vec::new();
    for l in stderr.lines() {
        if l.contains("read again from its publisher's history") {
            println!("{l}");
        }
        if l.contains("hetpatrol_shell::latest") {
            maps.push(l.to_owned());
        }
    }
    Some((r, stdout, maps))
}

/// The `silent_s` field of a log line.
fn silent_s(line: &str) -> f64 {
    let at = line.find("silent_s=").expect("a silent_s field") + "silent_s=".len();
    line[at..]
        .trim_start_matches('"')
        .split(|c: char| c == '"' || c.is_whitespace())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn nothing_is_lost_across_loss_duplication_reordering_and_a_30_s_partition() {
    // 8 s clean while the fleet finds itself; 17 s of 30% loss with 5% duplicates and 5%
    // reordering; a 30 s partition; 20 s healed and clean.
    let Some((r, stdout, maps)) = across_the_link(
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
    let rows = util::metrics_rows(&std::fs::read_to_string(r["csv"].as_str().unwrap()).unwrap());
    let (down, up) = (unix_of(&stdout, "25.0"), unix_of(&stdout, "55.0"));
    let cut: Vec<u32> = online_between(&rows, down + 4.0, up)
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
    // The partition silenced the estimate and the idleness map of every planner (4 ASVs
    // and the drone): each said so, and each such stream flowed again, from the live
    // subscription or a second reading, within 15 s of the heal (its silence began at most
    // a few seconds before the 30 s partition).
    for l in &maps {
        println!("{l}");
    }
    let warned = |topic: &str| {
        maps.iter()
            .filter(|l| l.contains("no map for a while") && l.contains(topic))
            .count()
    };
    let flowed: Vec<&String> = maps
        .iter()
        .filter(|l| l.contains("the map flows again"))
        .collect();
    for topic in [
        "/importance_estimate/image\"",
        "/idleness/asv/image\"",
        "/idleness/total/image\"",
    ] {
        let back = flowed.iter().filter(|l| l.contains(topic)).count();
        assert!(back >= warned(topic), "{topic}: {maps:#?}");
    }
    assert!(
        warned("/importance_estimate/image") >= 5
            && warned("/idleness/asv/image") >= 4
            && warned("/idleness/total/image") >= 1,
        "{maps:#?}"
    );
    for l in &flowed {
        assert!(silent_s(l) < 30.0 + 15.0, "{l}");
    }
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
