//! `sim render` and `sim record` end to end: PNG statistics, recording contents and
//! determinism.

use flowgrasp_engine::recording::RecordingReader;
use flowgrasp_sim::cli::{RecordArgs, RenderArgs, record, render, sibling};
use flowgrasp_sim::image_out::read_png;

#[test]
fn render_writes_intensity_event_and_top_view_pngs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let args = RenderArgs {
        out: dir.path().to_path_buf(),
        window_ms: 30.0,
        ..RenderArgs::default()
    };
    let report = render(&args).expect("render");

    let intensity = read_png(&report.intensity).expect("intensity.png");
    assert_eq!(
        (intensity.width, intensity.height, intensity.channels),
        (346, 260, 1)
    );
    // Boxes (albedo 0.8, 0.65, 0.92, lit ~0.95) are bright; the table (0.35 +- 15 %) is dark.
    let bright = intensity.data.iter().filter(|&&v| v > 140).count();
    let dark = intensity
        .data
        .iter()
        .filter(|&&v| (60..110).contains(&v))
        .count();
    assert!(bright > 5_000, "{bright} object pixels");
    assert!(dark > 30_000, "{dark} table pixels");
    assert!(
        bright + dark > 80_000,
        "{bright} + {dark} of 89 960 pixels are neither object nor table"
    );

    let events = read_png(&report.events).expect("events.png");
    assert_eq!(
        (events.width, events.height, events.channels),
        (346, 260, 3)
    );
    let (time, legend) = (report.events_time, report.events_legend);
    let in_caption = |i: usize| {
        let (x, y) = ((i % 346) as i64, (i / 346) as i64);
        time.contains(x, y) || legend.contains(x, y)
    };
    let px: Vec<&[u8]> = events
        .data
        .chunks(3)
        .enumerate()
        .filter(|(i, _)| !in_caption(*i))
        .map(|(_, p)| p)
        .collect();
    let on = px.iter().filter(|p| **p == [0, 0, 255]).count();
    let off = px.iter().filter(|p| **p == [255, 0, 0]).count();
    let white = px.iter().filter(|p| **p == [255, 255, 255]).count();
    assert_eq!(
        on + off + white,
        px.len(),
        "only white, blue and red pixels outside the captions"
    );
    // The camera moves along +y: the box edges give both polarities, most pixels stay quiet.
    assert!(on > 200 && off > 200, "ON {on}, OFF {off}");
    assert!(white > px.len() / 2);
    // The legend in the top right corner: an ON swatch, an OFF swatch, black text; the time
    // window "t 0.000-0.030 s" in the top left.
    assert_eq!((legend.x + legend.w, legend.y, legend.h), (346, 0, 22));
    assert_eq!((time.x, time.y, time.w, time.h), (0, 0, 2 + 15 * 8 + 2, 12));
    let at = |x: i64, y: i64| {
        let i = ((y * 346 + x) * 3) as usize;
        events.data[i..i + 3].to_vec()
    };
    assert_eq!(at(legend.x + 2, 2), [0, 0, 255]);
    assert_eq!(at(legend.x + 9, 19), [255, 0, 0]);
    let ink = |r: flowgrasp_engine::picture::Rect| {
        (r.x..r.x + r.w)
            .flat_map(|x| (r.y..r.y + r.h).map(move |y| (x, y)))
            .filter(|&(x, y)| at(x, y) == [0, 0, 0])
            .count()
    };
    assert!(
        ink(legend) > 30 && ink(time) > 60,
        "text pixels {} {}",
        ink(legend),
        ink(time)
    );
    assert!(report.event_count >= on + off);

    let top = read_png(&report.top).expect("top.png");
    assert_eq!(top.channels, 3);
    let black = top.data.chunks(3).filter(|p| *p == [0, 0, 0]).count();
    // Three ids, each digit 3x5 font pixels of 4x4: at least 3 * 7 * 16 black pixels.
    assert!(black >= 3 * 7 * 16, "{black} black pixels");
    let objects = top
        .data
        .chunks(3)
        .filter(|p| p[0] > 140 && p[2] < p[0])
        .count();
    // Footprints 150 + 150 + 70 cm^2 at 2 mm pixels: about 9250 pixels.
    assert!(
        (7_000..12_000).contains(&objects),
        "{objects} object pixels in the top view"
    );
}

fn read_all(path: &std::path::Path) -> (String, u64, usize) {
    let mut reader = RecordingReader::open(path).expect("open");
    let kind = reader.header().kind.clone();
    let mut events = Vec::new();
    let mut others = 0;
    while let Some((_, payload)) = reader.next_block(&mut events).expect("block") {
        others += payload.is_some() as usize;
    }
    (kind, events.len() as u64, others)
}

#[test]
fn record_is_deterministic_and_readable() {
    let dir = tempfile::tempdir().expect("temp dir");
    let args = |name: &str, seed: u64| RecordArgs {
        out: dir.path().join(name),
        seed,
        duration_s: 0.1,
        ..RecordArgs::default()
    };
    let a = record(&args("a.fgr", 7)).expect("record a");
    let b = record(&args("b.fgr", 7)).expect("record b");
    let c = record(&args("c.fgr", 8)).expect("record c");
    assert!(a.events > 100, "{} events", a.events);
    for ((kind, pa), (_, pb)) in a.files.iter().zip(&b.files) {
        let (ba, bb) = (
            std::fs::read(pa).expect("read"),
            std::fs::read(pb).expect("read"),
        );
        assert_eq!(ba, bb, "{kind} recordings differ for the same seed");
    }
    let events_c = std::fs::read(&c.files[0].1).expect("read");
    assert_ne!(
        std::fs::read(&a.files[0].1).expect("read"),
        events_c,
        "another seed gives other events"
    );

    let (kind, events, _) = read_all(&a.files[0].1);
    assert_eq!(kind, "events");
    assert_eq!(events, a.events);
    let (kind, _, blocks) = read_all(&sibling(&dir.path().join("a.fgr"), "poses"));
    assert_eq!(kind, "poses");
    assert_eq!(blocks, 10, "one poses block per 10 ms slice");
    let (kind, _, blocks) = read_all(&sibling(&dir.path().join("a.fgr"), "camera"));
    assert_eq!((kind.as_str(), blocks), ("camera", 1));
}

#[test]
fn bad_arguments_are_clear_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    let err = render(&RenderArgs {
        scene: "nope".into(),
        out: dir.path().into(),
        ..RenderArgs::default()
    })
    .unwrap_err();
    assert!(err.contains("unknown scene 'nope'"), "{err}");
    let err = record(&RecordArgs {
        trajectory: "spiral".into(),
        out: dir.path().join("x.fgr"),
        ..RecordArgs::default()
    })
    .unwrap_err();
    assert!(err.contains("unknown trajectory"), "{err}");
}
