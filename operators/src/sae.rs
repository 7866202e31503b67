//! `sae`: the paper's four surfaces of active events (section "Visual Servoing"): SAE (the
//! latest event per pixel and polarity), SAFE (corner events), SALE (the target's corners)
//! and SAVE (the virtual robust centroid), kept as timestamp surfaces and rendered to PNG
//! side by side: SAE red (OFF) and blue (ON), SAFE yellow, SALE green, SAVE a purple block,
//! each pixel shown while its latest event is younger than `decay_us`; a legend of those
//! colours in the top right corner, the event time in the top left.

use flowgrasp_engine::payload::{Cluster, Record};
use flowgrasp_engine::picture::{Corner, Image, time_text};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{BuildContext, Event, OpError, Operator, Output, Payload, PortKind};
use serde::Deserialize;
use std::path::PathBuf;

/// A surface of active events: per pixel the latest time + 1 (0 = never), and its polarity.
#[derive(Clone)]
pub struct Surface {
    width: usize,
    height: usize,
    times: Vec<u64>,
    on: Vec<bool>,
}

impl Surface {
    pub fn new(width: u16, height: u16) -> Self {
        let n = width as usize * height as usize;
        Surface {
            width: width as usize,
            height: height as usize,
            times: vec![0; n],
            on: vec![false; n],
        }
    }

    /// Adds events; those outside the surface are ignored.
    pub fn add(&mut self, events: &[Event]) {
        for e in events {
            let (x, y) = (e.x as usize, e.y as usize);
            if x < self.width && y < self.height {
                let i = y * self.width + x;
                self.times[i] = self.times[i].max(e.t + 1);
                self.on[i] = e.polarity;
            }
        }
    }

    /// Whether pixel i is active at `now` (its latest event is younger than `decay`), and
    /// its polarity.
    pub fn active(&self, i: usize, now: u64, decay: u64) -> Option<bool> {
        let t = self.times[i];
        (t > 0 && now < (t - 1).saturating_add(decay)).then_some(self.on[i])
    }
}

/// The four layers.
pub struct Layers {
    pub sae: Surface,
    pub safe: Surface,
    pub sale: Surface,
    pub save: Option<[f64; 2]>,
}

impl Layers {
    pub fn new(width: u16, height: u16) -> Self {
        Layers {
            sae: Surface::new(width, height),
            safe: Surface::new(width, height),
            sale: Surface::new(width, height),
            save: None,
        }
    }

    /// The four layers side by side as an RGB image (width 4 w, height h).
    pub fn render(&self, now: u64, decay: u64) -> (usize, usize, Vec<u8>) {
        let (w, h) = (self.sae.width, self.sae.height);
        let stride = 4 * w;
        let mut rgb = vec![0u8; stride * h * 3];
        let mut put = |panel: usize, x: usize, y: usize, c: [u8; 3]| {
            let i = (y * stride + panel * w + x) * 3;
            rgb[i..i + 3].copy_from_slice(&c);
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if let Some(on) = self.sae.active(i, now, decay) {
                    put(0, x, y, if on { SAE_ON } else { SAE_OFF });
                }
                if self.safe.active(i, now, decay).is_some() {
                    put(1, x, y, SAFE);
                }
                if self.sale.active(i, now, decay).is_some() {
                    put(2, x, y, SALE);
                }
            }
        }
        if let Some([cx, cy]) = self.save {
            if cx.is_finite() && cy.is_finite() {
                let (cx, cy) = (cx.round() as i64, cy.round() as i64);
                for y in cy - 3..=cy + 3 {
                    for x in cx - 3..=cx + 3 {
                        if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                            put(3, x as usize, y as usize, SAVE);
                        }
                    }
                }
            }
        }
        // Thin grey separators between the panels.
        for panel in 1..4 {
            for y in 0..h {
                put(panel, 0, y, [70, 70, 70]);
            }
        }
        (stride, h, rgb)
    }

    /// The rendering with its legend and the time `now` in the corners.
    pub fn picture(&self, now: u64, decay: u64) -> Image {
        let (width, height, data) = self.render(now, decay);
        let mut picture = Image {
            width: width as u32,
            height: height as u32,
            channels: 3,
            data,
        };
        let (ink, paper) = ([255, 255, 255], [40, 40, 40]);
        picture.caption(Corner::TopLeft, &[(None, &time_text(now))], ink, paper);
        picture.caption(Corner::TopRight, &LEGEND, ink, paper);
        picture
    }
}

pub const SAE_ON: [u8; 3] = [40, 90, 255];
pub const SAE_OFF: [u8; 3] = [255, 50, 40];
pub const SAFE: [u8; 3] = [255, 220, 0];
pub const SALE: [u8; 3] = [60, 220, 60];
pub const SAVE: [u8; 3] = [200, 60, 255];
const LEGEND: [(Option<[u8; 3]>, &str); 5] = [
    (Some(SAE_ON), "SAE ON"),
    (Some(SAE_OFF), "SAE OFF"),
    (Some(SAFE), "SAFE corners"),
    (Some(SALE), "SALE target"),
    (Some(SAVE), "SAVE centroid"),
];

#[derive(Deserialize)]
struct Params {
    width: u16,
    height: u16,
    decay_us: u64,
    render_every_us: u64,
    dir: Option<PathBuf>,
}

struct SaeOperator {
    layers: Layers,
    params: Params,
    next_render: Option<u64>,
    now: u64,
}

impl Operator for SaeOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        match (input, data) {
            (0, Payload::Events(e)) => {
                self.now = self.now.max(time).max(e.last().map_or(0, |e| e.t));
                self.layers.sae.add(&e);
            }
            (1, Payload::Events(e)) => self.layers.safe.add(&e),
            (2, Payload::Events(e)) => self.layers.sale.add(&e),
            (3, Payload::Clusters(c)) => self.layers.save = c.first().map(|c: &Cluster| c.centroid),
            (_, other) => {
                return Err(OpError::unexpected_input("sae", input, other.kind()));
            }
        }
        let due = *self.next_render.get_or_insert(self.now);
        if self.now >= due {
            self.next_render = Some(self.now.saturating_add(self.params.render_every_us.max(1)));
            let mut record = serde_json::json!({ "t": self.now });
            if let Some(dir) = &self.params.dir {
                let picture = self.layers.picture(self.now, self.params.decay_us);
                std::fs::create_dir_all(dir).map_err(|e| {
                    OpError::new(format!("sae: cannot create {}: {e}", dir.display()))
                })?;
                let path = dir.join(format!("sae_{:012}.png", self.now));
                picture
                    .write_png(&path)
                    .map_err(|e| OpError::new(format!("sae: {e}")))?;
                record["png"] = serde_json::Value::from(path.display().to_string());
            }
            out.emit(0, time, Payload::Records(vec![Record::new(record)]));
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let params: Params = ctx.params()?;
    let layers = Layers::new(params.width, params.height);
    Ok(Box::new(SaeOperator {
        layers,
        params,
        next_render: None,
        now: 0,
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "sae",
        "The four surfaces of active events (SAE, SAFE, SALE, SAVE), rendered to PNG side by side",
        build,
    )
    .input(PortSpec::new(
        "events",
        PortKind::Events,
        "all events (SAE)",
    ))
    .input(PortSpec::new("corners", PortKind::Events, "corner events (SAFE)").optional())
    .input(
        PortSpec::new(
            "target",
            PortKind::Events,
            "the target's corner events (SALE)",
        )
        .optional(),
    )
    .input(PortSpec::new("centroid", PortKind::Clusters, "the robust centroid (SAVE)").optional())
    .output(PortSpec::new(
        "frames",
        PortKind::Records,
        "one record per rendering: time and PNG path",
    ))
    .param(ParamSpec::int("width", 346, "sensor width, pixels").range(1.0, 65535.0))
    .param(ParamSpec::int("height", 260, "sensor height, pixels").range(1.0, 65535.0))
    .param(
        ParamSpec::int(
            "decay_us",
            30_000,
            "a pixel is shown while its latest event is younger, µs",
        )
        .range(1.0, 1e12),
    )
    .param(
        ParamSpec::int(
            "render_every_us",
            100_000,
            "event time between renderings, µs",
        )
        .range(1.0, 1e12),
    )
    .param(
        ParamSpec::path(
            "dir",
            PathRole::OutputFolder,
            "directory for the PNG files (unset: no files)",
        )
        .unset(),
    )
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::context_with_defaults;

    #[test]
    fn layers_render_with_their_colours() {
        let mut layers = Layers::new(20, 10);
        layers.sae.add(&[
            Event::new(100, 1, 1, true),
            Event::new(100, 2, 1, false),
            Event::new(100, 50, 50, true),
        ]);
        layers.safe.add(&[Event::new(100, 3, 3, true)]);
        layers.save = Some([10.0, 5.0]);
        let (w, h, rgb) = layers.render(200, 1000);
        assert_eq!((w, h), (80, 10));
        let px = |x: usize, y: usize| &rgb[(y * w + x) * 3..(y * w + x) * 3 + 3];
        assert_eq!(px(1, 1), [40, 90, 255]);
        assert_eq!(px(2, 1), [255, 50, 40]);
        assert_eq!(px(20 + 3, 3), [255, 220, 0]);
        assert_eq!(px(60 + 10, 5), [200, 60, 255]);
        // Decayed: nothing shown.
        let (_, _, old) = layers.render(10_000, 1000);
        assert_eq!(&old[(w + 1) * 3..(w + 1) * 3 + 3], [0, 0, 0]);
    }

    #[test]
    fn operator_writes_png_files() {
        let dir = std::env::temp_dir().join(format!("flowgrasp-sae-{}", std::process::id()));
        let mut op = build(&mut context_with_defaults(
            &spec(),
            serde_json::json!({"dir": dir.display().to_string()}),
        ))
        .unwrap();
        let mut out = Output::default();
        op.on_data(
            0,
            0,
            Payload::Events(vec![Event::new(5, 10, 100, true)]),
            &mut out,
        )
        .unwrap();
        let records = out.take();
        let Payload::Records(r) = &records[0].2 else {
            panic!()
        };
        let path = PathBuf::from(r[0].0["png"].as_str().unwrap());
        let png = flowgrasp_engine::picture::read_png(&path).unwrap();
        assert_eq!((png.width, png.height, png.channels), (4 * 346, 260, 3));
        let at = |x: u32, y: u32| png.data[((y * png.width + x) * 3) as usize..][..3].to_vec();
        assert_eq!(at(10, 100), SAE_ON, "the event");
        // The legend's five swatches down the top right corner, the time "t 0.000 s" (9
        // characters) top left, white on dark grey.
        let x = png.width - (2 + 10 + 13 * 8 + 2) + 2;
        for (k, colour) in [SAE_ON, SAE_OFF, SAFE, SALE, SAVE].into_iter().enumerate() {
            assert_eq!(at(x + 3, 2 + 10 * k as u32 + 3), colour, "swatch {k}");
        }
        let text = (0..2 + 9 * 8 + 2)
            .flat_map(|x| (0..12).map(move |y| (x, y)))
            .filter(|&(x, y)| at(x, y) == [255, 255, 255])
            .count();
        assert!(text > 60, "{text} pixels of the time");
        assert_eq!(at(2 + 9 * 8 + 2, 0), [0, 0, 0], "the time's box ends there");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
