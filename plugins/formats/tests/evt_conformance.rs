//! EVT 2.0 / EVT 3.0 conformance on fixtures made with faery 0.7.1 (`pip install faery`) by
//! tests/fixtures/make_evt.py: 112 639 events chosen by the script (runs of neighbouring
//! pixels, so the EVT3 file has VECT_12 / VECT_8 words, and a span across the 24-bit EVT3
//! time wrap at 2^24 µs), written with faery's encoder and decoded again by faery's decoder;
//! the script asserts that decode equals the chosen events and prints the figures below.

#[path = "common_digest.rs"]
mod common;

use common::{Summary, data, read_all, summarise};
use flowgrasp_engine::Resolution;
use flowgrasp_formats::format::{self, Options};

fn expected() -> Summary {
    Summary {
        events: 112_639,
        on: 56_686,
        first: (16_000_000, 400, 328, true),
        last: (17_497_479, 539, 99, true),
        sha256: "654ce446ca952c7004c03886d2315de90f7938dc6c0305b1660d1134377e3b93".into(),
    }
}

#[test]
fn evt3_fixture_matches_faery() {
    let path = data("faery_evt3_640x480.raw");
    assert_eq!(format::detect(&path).unwrap().name, "evt3");
    assert_eq!(
        summarise(&read_all(&path, "auto", &Options::new())),
        expected()
    );
    let reader = format::open(&path, "evt3", &Options::new()).unwrap();
    assert_eq!(
        reader.resolution(),
        Some(Resolution {
            width: 640,
            height: 480
        })
    );
}

#[test]
fn evt2_fixture_matches_faery() {
    let path = data("faery_evt2_640x480.raw");
    assert_eq!(format::detect(&path).unwrap().name, "evt2");
    assert_eq!(
        summarise(&read_all(&path, "auto", &Options::new())),
        expected()
    );
}

#[test]
fn info_reports_the_exact_span() {
    let info = flowgrasp_formats::tools::info(
        &data("faery_evt3_640x480.raw"),
        "auto",
        &Default::default(),
    )
    .unwrap();
    assert_eq!(info["format"], "evt3");
    assert_eq!(info["events"], 112_639);
    assert_eq!(info["t_first_us"], 16_000_000);
    assert_eq!(info["t_last_us"], 17_497_479);
    assert_eq!(info["width"], 640);
}
