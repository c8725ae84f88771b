//! Plots and the HTML report: produced for the shipped scenario, well-formed, with the
//! expected series and labels (their structure, not their pixels), and rendered by a browser.

mod common;

use common::{bumpyield, here};
use quick_xml::events::Event;
use std::path::Path;

/// Parses an XML/XHTML document and returns its text nodes; panics if it is not well-formed.
fn texts(xml: &str) -> Vec<String> {
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    let mut out = Vec::new();
    loop {
        match reader.read_event() {
            Ok(Event::Eof) => break,
            Ok(Event::Text(t)) => {
                let text = t.unescape().expect("text unescapes").trim().to_string();
                if !text.is_empty() {
                    out.push(text);
                }
            }
            Ok(_) => {}
            Err(e) => panic!("not well-formed at byte {}: {e}", reader.buffer_position()),
        }
    }
    out
}

/// The labels of a figure: its text that is not a tick number.
fn labels(xml: &str) -> Vec<String> {
    let mut out: Vec<String> = texts(xml)
        .into_iter()
        .filter(|t| t.parse::<f64>().is_err())
        .collect();
    out.dedup();
    out
}

#[test]
fn crossing_plot_shows_stroke_speeds_power_and_acceleration() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = bumpyield(
        dir.path(),
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "5mph",
            "--plot",
            "c.svg",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let svg = std::fs::read_to_string(dir.path().join("c.svg")).expect("svg written");
    insta::assert_snapshot!(labels(&svg).join("\n"));

    let run = bumpyield(
        dir.path(),
        &[
            "crossing",
            "--vehicle",
            "class-f",
            "--speed",
            "8kmh",
            "--plot",
            "truck.png",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let png = std::fs::read(dir.path().join("truck.png")).expect("png written");
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );

    let run = bumpyield(
        dir.path(),
        &[
            "crossing",
            "--vehicle",
            "class-f",
            "--speed",
            "8kmh",
            "--plot",
            "truck.svg",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let truck = labels(&std::fs::read_to_string(dir.path().join("truck.svg")).expect("svg"));
    for axle in ["axle 1 on", "axle 2 off", "axle 3 on", "axle 3 off"] {
        assert!(truck.iter().any(|t| t == axle), "{axle} missing: {truck:?}");
    }
    let bad = bumpyield(
        dir.path(),
        &[
            "crossing",
            "--vehicle",
            "class-d",
            "--speed",
            "5mph",
            "--plot",
            "c.pdf",
        ],
    );
    assert_eq!(bad.code, 2);
    assert!(
        bad.stderr
            .contains("expected a file name ending in .svg or .png"),
        "{}",
        bad.stderr
    );
}

#[test]
fn study_plots_label_their_axes_and_series() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = bumpyield(
        dir.path(),
        &[
            "sweep",
            "--vehicle",
            "class-a,class-d,bus",
            "--speeds",
            "2..12mph:2",
            "--plot",
            "speed.svg",
            "--out",
            "s.csv",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let speed = labels(&std::fs::read_to_string(dir.path().join("speed.svg")).expect("svg"));
    for label in [
        "crossing speed (mph)",
        "energy to the load per crossing (J)",
        "peak generated power (W)",
        "class-a",
        "class-d",
        "bus",
    ] {
        assert!(
            speed.iter().any(|t| t == label),
            "{label} missing: {speed:?}"
        );
    }
    let run = bumpyield(
        dir.path(),
        &[
            "sweep",
            "--vehicle",
            "class-d",
            "--speeds",
            "5mph",
            "--param",
            "r_o=5..500:log6",
            "--param",
            "mmr=true,false",
            "--plot",
            "load.svg",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let load = labels(&std::fs::read_to_string(dir.path().join("load.svg")).expect("svg"));
    for label in ["r_o (Ω)", "class-d, mmr=true", "class-d, mmr=false"] {
        assert!(load.iter().any(|t| t == label), "{label} missing: {load:?}");
    }
}

/// campus-lot's report, and what the run printed.
fn report_and_table(dir: &Path) -> (String, String) {
    let scenario = here().join("scenarios/campus-lot");
    let run = bumpyield(
        dir,
        &[
            "run",
            &scenario.to_string_lossy(),
            "--report",
            "--out",
            "out",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("kWh/year"), "{}", run.stdout);
    let html = std::fs::read_to_string(dir.join("out/report.html")).expect("report written");
    (html, run.stdout)
}

fn report(dir: &Path) -> String {
    report_and_table(dir).0
}

/// The `<svg id="ID" ...>...</svg>` figure of a page.
fn figure<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html
        .find(&format!("<svg id=\"{id}\""))
        .unwrap_or_else(|| panic!("no <svg id=\"{id}\"> in the report"));
    let end = html[start..].find("</svg>").expect("closed") + start + 6;
    &html[start..end]
}

#[test]
fn report_is_one_self_contained_well_formed_page() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (html, table) = report_and_table(dir.path());
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http"),
        "no network resources"
    );
    assert!(
        !html.contains("<script") && !html.contains("<link"),
        "no external resources"
    );
    // Every figure found by its id: the rankings, the month by month view and the calendar,
    // the two sites' day types, energy by class, speeds, two hourly profiles, comfort.
    let ids = [
        "site-ranking",
        "design-ranking",
        "monthly",
        "calendar",
        "day-types-entry",
        "day-types-exit",
        "per-class",
        "speeds",
        "hourly",
        "hourly-energy",
        "comfort",
    ];
    for id in ids {
        texts(figure(&html, id));
    }
    assert_eq!(
        html.matches("<svg").count(),
        ids.len(),
        "every figure has an id"
    );
    assert!(
        !html.contains("id=\"map\""),
        "campus-lot's sites have no positions"
    );
    assert!(!html.contains("NaN") && !html.contains(">inf"));
    // P50 and P90 are the year's: a whisker on the year's column alone, none across the day
    // types; both sites and the three designs have their whiskers in the rankings.
    assert_eq!(
        figure(&html, "day-types-entry")
            .matches("<title>P90")
            .count(),
        1
    );
    assert_eq!(
        figure(&html, "site-ranking").matches("<title>P90").count(),
        2
    );
    assert_eq!(
        figure(&html, "design-ranking")
            .matches("<title>P90")
            .count(),
        3
    );
    // Twelve months, each with its factor; the calendar has every day of 2027.
    let monthly = texts(figure(&html, "monthly"));
    assert!(monthly.iter().any(|t| t == "× 0.85"), "{monthly:?}");
    assert_eq!(
        figure(&html, "calendar").matches("<title>2027-").count(),
        365
    );
    // Units people read: campus-lot's sites make under 0.1 kWh a day, so Wh; speeds in mph.
    let t = texts(&html);
    assert!(t.iter().any(|s| s == "59.3 Wh"), "entry's weekday in Wh");
    assert!(texts(figure(&html, "speeds"))
        .iter()
        .any(|s| s == "speed at the bump (mph)"));
    // The all-sites row has its P50 and P90 (numbers, not "-").
    let all = t
        .iter()
        .position(|s| s == "all sites")
        .expect("all sites row");
    assert!(
        t[all + 2].parse::<f64>().is_ok() && t[all + 3].parse::<f64>().is_ok(),
        "{:?}",
        &t[all..all + 4]
    );
    insta::assert_snapshot!(
        "campus_lot_run_table",
        table.replace(&dir.path().display().to_string(), "DIR")
    );
    let t = texts(&html);
    let headings: Vec<&String> = t
        .iter()
        .filter(|s| s.chars().next().is_some_and(char::is_alphabetic) && s.len() < 80)
        .collect();
    for expected in [
        "Summary",
        "Energy per day type",
        "Energy per crossing by vehicle class",
        "Crossing speeds",
        "The day, hour by hour",
        "Comfort",
        "Month by month",
        "Design candidates on the same traffic",
        "Defaults applied",
        "kWh per year",
        "speed at the bump (mph)",
        "hour of the day",
        "share of crossings (%)",
    ] {
        assert!(
            headings.iter().any(|h| h.as_str() == expected),
            "{expected} missing"
        );
    }
}

#[test]
#[ignore = "needs Chromium: run cargo xtask test"]
fn report_renders_in_a_headless_browser() {
    let chromium = std::env::var_os("BUMPYIELD_CHROMIUM")
        .map(std::path::PathBuf::from)
        .or_else(|| {
            ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
                .into_iter()
                .map(std::path::PathBuf::from)
                .find(|p| p.exists())
        });
    let Some(chromium) = chromium else {
        panic!(
            "this test needs Chromium: run `cargo xtask test` (it installs Debian's chromium as \
             root), or apt-get install chromium, or set BUMPYIELD_CHROMIUM"
        );
    };
    let dir = tempfile::tempdir().expect("temp dir");
    report(dir.path());
    let page = dir.path().join("out/report.html");
    let shot = dir.path().join("report.png");
    let out = std::process::Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--window-size=1100,4000",
        ])
        .arg(format!(
            "--user-data-dir={}",
            dir.path().join("profile").display()
        ))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "chromium failed: {stderr}");
    assert!(
        !stderr.contains("CONSOLE"),
        "the page logged to the console: {stderr}"
    );
    let png = std::fs::read(&shot).expect("screenshot written");
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 100_000,
        "{} bytes",
        png.len()
    );
}
