//! Plots and the HTML report: produced for the shipped scenario, well-formed, with the
//! expected series and labels (their structure, not their pixels), and rendered by a browser.

mod common;

use common::{bumpyield, here};
use quick_xml::events::Event;
use std::collections::BTreeMap;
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
        .filter(|t| t.replace(' ', "").parse::<f64>().is_err())
        .collect();
    out.dedup();
    out
}

/// An element of a parsed SVG.
#[derive(Debug, Default)]
struct Node {
    name: String,
    attrs: BTreeMap<String, String>,
    children: Vec<Node>,
    text: String,
}

impl Node {
    fn attr(&self, key: &str) -> &str {
        self.attrs.get(key).map_or("", String::as_str)
    }

    /// This element and all below it, depth first.
    fn all(&self) -> Vec<&Node> {
        let mut out = vec![self];
        for child in &self.children {
            out.extend(child.all());
        }
        out
    }

    fn with_class(&self, class: &str) -> Vec<&Node> {
        self.all()
            .into_iter()
            .filter(|n| n.attr("class") == class)
            .collect()
    }

    /// The numbers of its geometry: a polyline's or polygon's points, a circle's centre and
    /// corners, a rectangle's corners.
    fn points(&self) -> Vec<(f64, f64)> {
        let num = |k: &str| self.attr(k).parse::<f64>().expect("a number");
        match self.name.as_str() {
            "polyline" | "polygon" => self
                .attr("points")
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').expect("x,y");
                    (x.parse().expect("x"), y.parse().expect("y"))
                })
                .collect(),
            "circle" => {
                let (x, y, r) = (num("cx"), num("cy"), num("r"));
                vec![(x - r, y - r), (x + r, y + r)]
            }
            "rect" => {
                let (x, y) = (num("x"), num("y"));
                vec![(x, y), (x + num("width"), y + num("height"))]
            }
            _ => vec![],
        }
    }
}

/// Parses an SVG document into elements; panics if it is not well-formed.
fn tree(xml: &str) -> Node {
    let element = |e: &quick_xml::events::BytesStart| Node {
        name: String::from_utf8_lossy(e.name().as_ref()).into_owned(),
        attrs: e
            .attributes()
            .map(|a| {
                let a = a.expect("an attribute");
                (
                    String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                    a.unescape_value().expect("a value").into_owned(),
                )
            })
            .collect(),
        ..Node::default()
    };
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    let mut open = vec![Node::default()];
    loop {
        let top = open.len() - 1;
        match reader.read_event() {
            Ok(Event::Start(e)) => open.push(element(&e)),
            Ok(Event::Empty(e)) => open[top].children.push(element(&e)),
            Ok(Event::End(_)) => {
                let done = open.pop().expect("an open element");
                open.last_mut().expect("a parent").children.push(done);
            }
            Ok(Event::Text(t)) => open[top]
                .text
                .push_str(t.unescape().expect("text unescapes").trim()),
            Ok(Event::Eof) => break,
            Ok(_) => {}
            Err(e) => panic!("not well-formed at byte {}: {e}", reader.buffer_position()),
        }
    }
    open.pop().expect("the document")
}

/// How a series or a legend entry is drawn, read from its elements: the line's colour, width
/// and dash pattern, and its marker's elements with their colours and shape (relative to the
/// marker's corner).
fn drawn_look(group: &Node) -> String {
    let dashes = group
        .children
        .iter()
        .find(|c| c.name == "g" && c.attrs.contains_key("stroke-dasharray"))
        .expect("a line");
    let line = dashes
        .children
        .iter()
        .find(|c| c.name == "polyline")
        .expect("a polyline");
    let marker = group
        .children
        .iter()
        .find(|c| c.attr("class") == "marker")
        .map_or(String::from("no marker"), |m| {
            let points: Vec<(f64, f64)> = m.children.iter().flat_map(Node::points).collect();
            let x0 = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            let y0 = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            m.children
                .iter()
                .map(|c| {
                    let shape: Vec<String> = c
                        .points()
                        .iter()
                        .map(|(x, y)| format!("{},{}", x - x0, y - y0))
                        .collect();
                    format!(
                        "{} fill={} stroke={} {}",
                        c.name,
                        c.attr("fill"),
                        c.attr("stroke"),
                        shape.join(" ")
                    )
                })
                .collect::<Vec<_>>()
                .join("; ")
        });
    format!(
        "line {} width {} dashes {} | {marker}",
        line.attr("stroke"),
        line.attr("stroke-width"),
        dashes.attr("stroke-dasharray")
    )
}

/// Checks that a figure's legend decodes: every named series has one look wherever it is
/// drawn, no two series look alike, and each legend entry carries its series' name and is
/// drawn exactly as it is, right of every curve.
fn check_legend(figure: &str, svg: &str) {
    let root = tree(svg);
    let mut looks: BTreeMap<String, String> = BTreeMap::new();
    let mut right_of_curves = f64::NEG_INFINITY;
    for series in root.with_class("series") {
        for line in series.all().into_iter().filter(|n| n.name == "polyline") {
            right_of_curves = line
                .points()
                .iter()
                .map(|p| p.0)
                .fold(right_of_curves, f64::max);
        }
        let name = series.attr("data-name");
        if name.is_empty() {
            continue;
        }
        let look = drawn_look(series);
        let first = looks
            .entry(name.to_string())
            .or_insert_with(|| look.clone());
        assert_eq!(*first, look, "{figure}: {name} is drawn two ways");
    }
    assert!(!looks.is_empty(), "{figure}: no named series");
    let distinct: std::collections::BTreeSet<&String> = looks.values().collect();
    assert_eq!(
        distinct.len(),
        looks.len(),
        "{figure}: series look alike: {looks:#?}"
    );
    let entries = root.with_class("legend-entry");
    assert_eq!(
        entries.len(),
        looks.len(),
        "{figure}: one legend entry per series"
    );
    for entry in entries {
        let name = entry.attr("data-name");
        let text: Vec<&str> = entry
            .all()
            .into_iter()
            .filter(|n| n.name == "text")
            .map(|n| n.text.as_str())
            .collect();
        assert_eq!(
            text,
            [name],
            "{figure}: the legend entry's text is its series' name"
        );
        assert_eq!(
            looks.get(name),
            Some(&drawn_look(entry)),
            "{figure}: the legend entry {name} is not drawn as its series"
        );
        let left = entry
            .all()
            .iter()
            .flat_map(|n| n.points())
            .map(|p| p.0)
            .fold(f64::INFINITY, f64::min);
        assert!(
            left > right_of_curves,
            "{figure}: the legend entry {name} lies over the data"
        );
    }
}

/// Checks every number a figure prints: no `-0`, no trailing zeros after a decimal point,
/// thousands separated by spaces.
fn check_ticks(figure: &str, svg: &str) {
    let numbers = texts(svg).into_iter().filter(|t| {
        t.chars().any(|c| c.is_ascii_digit())
            && t.chars().all(|c| c.is_ascii_digit() || " .-".contains(c))
    });
    let mut count = 0;
    for t in numbers {
        count += 1;
        let value: f64 = t.replace(' ', "").parse().expect("a number");
        if value == 0.0 {
            assert_eq!(t, "0", "{figure}: zero printed as {t}");
        }
        if let Some((_, fraction)) = t.split_once('.') {
            assert!(
                !fraction.is_empty() && !fraction.ends_with('0'),
                "{figure}: {t}"
            );
        }
        let whole = t
            .trim_start_matches('-')
            .split('.')
            .next()
            .unwrap_or_default();
        let groups: Vec<&str> = whole.split(' ').collect();
        assert!(
            (1..=3).contains(&groups[0].len()) && groups[1..].iter().all(|g| g.len() == 3),
            "{figure}: {t} is not grouped by thousands"
        );
    }
    assert!(count > 10, "{figure}: only {count} tick labels");
}

/// The `bumpyield sweep` command lines of the README, docs/guide.md and scenarios/README.md,
/// without the program's name and the comments.
fn readme_sweeps() -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for file in ["README.md", "docs/guide.md", "scenarios/README.md"] {
        let text = std::fs::read_to_string(here().join(file)).expect("README");
        for line in text.lines().map(str::trim) {
            if let Some(command) = line.strip_prefix("bumpyield sweep ") {
                let command = command.split('#').next().unwrap_or_default();
                let mut args = vec!["sweep".to_string()];
                args.extend(command.split_whitespace().map(String::from));
                out.push(args);
            }
        }
    }
    out
}

#[test]
fn every_readme_sweep_draws_a_legend_that_decodes() {
    let sweeps = readme_sweeps();
    assert!(sweeps.len() >= 5, "{sweeps:?}");
    let dir = tempfile::tempdir().expect("temp dir");
    for (i, args) in sweeps.iter().enumerate() {
        let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
        let figure = format!("sweep{i}.svg");
        let table = format!("sweep{i}.csv");
        // A README command that draws already names its file; the others get one.
        if !args.contains(&"--plot") {
            args.extend(["--plot", &figure]);
        }
        if !args.contains(&"--out") {
            args.extend(["--out", &table]);
        }
        let plot = args[args.iter().position(|a| *a == "--plot").expect("--plot") + 1];
        let run = bumpyield(dir.path(), &args);
        assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
        let svg = std::fs::read_to_string(dir.path().join(plot)).expect("svg written");
        let name = args.join(" ");
        check_legend(&name, &svg);
        check_ticks(&name, &svg);
    }
}

/// The axle contact labels of a crossing plot as text boxes (left, top, right, bottom),
/// estimated from their font size and length (0.6 em a character).
fn axle_label_boxes(svg: &str) -> Vec<(String, [f64; 4])> {
    tree(svg)
        .all()
        .into_iter()
        .filter(|n| n.name == "text" && n.text.starts_with("axle"))
        .map(|n| {
            assert_eq!(n.attr("text-anchor"), "start");
            assert_eq!(n.attr("dy"), "0.76em", "labels hang from their y");
            let num = |k: &str| n.attr(k).parse::<f64>().expect("a number");
            let (x, y, size) = (num("x"), num("y"), num("font-size"));
            let width = 0.6 * size * n.text.chars().count() as f64;
            (n.text.clone(), [x, y, x + width, y + size])
        })
        .collect()
}

#[test]
fn a_trucks_axle_labels_do_not_overprint() {
    let dir = tempfile::tempdir().expect("temp dir");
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
    let svg = std::fs::read_to_string(dir.path().join("truck.svg")).expect("svg");
    let boxes = axle_label_boxes(&svg);
    // Three axles, each hopping on and off the cover within a few pixels.
    assert!(boxes.len() >= 8, "{boxes:?}");
    for (i, (a, p)) in boxes.iter().enumerate() {
        for (b, q) in &boxes[..i] {
            let overlap = p[0] < q[2] && q[0] < p[2] && p[1] < q[3] && q[1] < p[3];
            assert!(!overlap, "{a} {p:?} overprints {b} {q:?}");
        }
    }
    check_legend("class-f crossing", &svg);
    check_ticks("class-f crossing", &svg);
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
    for label in [
        "r_o (Ω)",
        "mmr=true",
        "mmr=false",
        "class-d at 5.0 mph (8.0 km/h) over thesis, disc tyre",
    ] {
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
