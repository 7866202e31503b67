//! Event frames: the events of each `frame_us` of event time (frames aligned to multiples of
//! it), and their picture, white with ON events blue and OFF events red as in
//! `flowgrasp sim render`'s events.png.

use flowgrasp_engine::event::Event;

/// The events of one frame, `[start, end)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub start: u64,
    pub end: u64,
    pub events: Vec<Event>,
}

/// Cuts a time-ordered event stream into frames.
#[derive(Clone, Debug)]
pub struct Frames {
    frame_us: u64,
    current: Option<Frame>,
}

impl Frames {
    pub fn new(frame_us: u64) -> Self {
        Frames {
            frame_us: frame_us.max(1),
            current: None,
        }
    }

    /// Adds time-ordered events; frames that end before the last of them go to `done`.
    pub fn push(&mut self, events: &[Event], done: &mut Vec<Frame>) {
        for e in events {
            let start = e.t - e.t % self.frame_us;
            match &mut self.current {
                Some(frame) if frame.start == start => frame.events.push(*e),
                current => {
                    done.extend(current.take());
                    *current = Some(Frame {
                        start,
                        end: start + self.frame_us,
                        events: vec![*e],
                    });
                }
            }
        }
    }

    /// The last, unfinished frame (at the end of the stream).
    pub fn finish(&mut self) -> Option<Frame> {
        self.current.take()
    }
}

pub const BACKGROUND: [u8; 3] = [255, 255, 255];
pub const ON: [u8; 3] = [0, 0, 255];
pub const OFF: [u8; 3] = [255, 0, 0];

/// The frame as RGB pixels, row-major; a pixel shows its latest event; events outside the
/// sensor are left out.
pub fn rgb(frame: &Frame, width: u16, height: u16) -> Vec<u8> {
    let (w, h) = (width as usize, height as usize);
    let mut pixels: Vec<u8> = BACKGROUND.repeat(w * h);
    for e in &frame.events {
        let (x, y) = (e.x as usize, e.y as usize);
        if x < w && y < h {
            let i = (y * w + x) * 3;
            pixels[i..i + 3].copy_from_slice(if e.polarity { &ON } else { &OFF });
        }
    }
    pixels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_fall_into_frames_aligned_to_the_frame_length() {
        let mut frames = Frames::new(1000);
        let mut done = Vec::new();
        let e = |t, x| Event::new(t, x, 0, true);
        frames.push(&[e(10, 0), e(999, 1), e(1000, 2)], &mut done);
        assert_eq!(done.len(), 1);
        assert_eq!(
            (done[0].start, done[0].end, done[0].events.len()),
            (0, 1000, 2)
        );
        frames.push(&[e(3500, 3)], &mut done);
        assert_eq!(done.len(), 2);
        assert_eq!((done[1].start, done[1].events[0].x), (1000, 2));
        let last = frames.finish().expect("an open frame");
        assert_eq!((last.start, last.end, last.events.len()), (3000, 4000, 1));
        assert_eq!(frames.finish(), None);
    }

    #[test]
    fn the_picture_has_on_blue_off_red_and_the_latest_event_per_pixel() {
        let frame = Frame {
            start: 0,
            end: 10,
            events: vec![
                Event::new(1, 1, 0, true),
                Event::new(2, 0, 1, true),
                Event::new(3, 0, 1, false),
                Event::new(4, 9, 9, true),
            ],
        };
        let px = rgb(&frame, 2, 2);
        assert_eq!(px.len(), 12);
        assert_eq!(&px[0..3], &BACKGROUND);
        assert_eq!(&px[3..6], &ON);
        assert_eq!(&px[6..9], &OFF);
        assert_eq!(&px[9..12], &BACKGROUND);
    }
}
