//! Event batches to and from dv-processing's NumPy layout: 16-byte records of timestamp
//! (int64 µs, offset 0), x (int16, 8), y (int16, 10), polarity (int8, 12) and 3 bytes of
//! padding, as dv-processing 2.0.4's `EventStore.numpy()` lays them out.

use flowgrasp_engine::{Event, OpError};

pub const RECORD: usize = 16;

/// Writes `events` into `buffer` (`events.len() * RECORD` bytes).
pub fn write(events: &[Event], buffer: &mut [u8]) -> Result<(), OpError> {
    for (e, record) in events.iter().zip(buffer.chunks_exact_mut(RECORD)) {
        let t = i64::try_from(e.t)
            .map_err(|_| OpError::new(format!("event time {} us exceeds int64", e.t)))?;
        let (x, y) = match (i16::try_from(e.x), i16::try_from(e.y)) {
            (Ok(x), Ok(y)) => (x, y),
            _ => {
                return Err(OpError::new(format!(
                    "event at ({}, {}) exceeds dv-processing's int16 coordinates",
                    e.x, e.y
                )));
            }
        };
        record[0..8].copy_from_slice(&t.to_le_bytes());
        record[8..10].copy_from_slice(&x.to_le_bytes());
        record[10..12].copy_from_slice(&y.to_le_bytes());
        record[12] = e.polarity as u8;
        record[13..16].fill(0);
    }
    Ok(())
}

/// Reads records back into events; negative times or coordinates and times out of order
/// are errors naming the record.
pub fn read(bytes: &[u8]) -> Result<Vec<Event>, OpError> {
    if bytes.len() % RECORD != 0 {
        return Err(OpError::new(format!(
            "{} bytes of events is not a whole number of {RECORD}-byte records",
            bytes.len()
        )));
    }
    let mut events = Vec::with_capacity(bytes.len() / RECORD);
    for (i, r) in bytes.chunks_exact(RECORD).enumerate() {
        let t = i64::from_le_bytes(r[0..8].try_into().unwrap_or_default());
        let x = i16::from_le_bytes([r[8], r[9]]);
        let y = i16::from_le_bytes([r[10], r[11]]);
        let bad = |what: String| OpError::new(format!("returned event {i}: {what}"));
        let (Ok(t), Ok(x), Ok(y)) = (u64::try_from(t), u16::try_from(x), u16::try_from(y)) else {
            return Err(bad(format!(
                "timestamp {t}, x {x}, y {y}: none may be negative"
            )));
        };
        if let Some(last) = events.last().map(|e: &Event| e.t)
            && t < last
        {
            return Err(bad(format!(
                "timestamp {t} is earlier than the one before ({last}): events go in time order"
            )));
        }
        events.push(Event::new(t, x, y, r[12] != 0));
    }
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_survive_the_round_trip_with_dv_processing_offsets() {
        let events = vec![
            Event::new(5, 1, 2, true),
            Event::new(70_000, 345, 259, false),
        ];
        let mut buffer = vec![0xAA; events.len() * RECORD];
        write(&events, &mut buffer).unwrap();
        assert_eq!(
            &buffer[..16],
            &[5, 0, 0, 0, 0, 0, 0, 0, 1, 0, 2, 0, 1, 0, 0, 0]
        );
        assert_eq!(read(&buffer).unwrap(), events);
    }

    #[test]
    fn bad_records_are_errors_naming_the_record() {
        let mut buffer = vec![0; 2 * RECORD];
        write(
            &[Event::new(9, 0, 0, true), Event::new(3, 0, 0, true)],
            &mut buffer,
        )
        .unwrap();
        assert_eq!(
            read(&buffer).unwrap_err().to_string(),
            "returned event 1: timestamp 3 is earlier than the one before (9): events go in time order"
        );
        buffer[RECORD + 8..RECORD + 10].copy_from_slice(&(-1i16).to_le_bytes());
        assert_eq!(
            read(&buffer).unwrap_err().to_string(),
            "returned event 1: timestamp 3, x -1, y 0: none may be negative"
        );
        assert_eq!(
            read(&buffer[..20]).unwrap_err().to_string(),
            "20 bytes of events is not a whole number of 16-byte records"
        );
        assert_eq!(
            write(&[Event::new(0, 40_000, 0, true)], &mut buffer)
                .unwrap_err()
                .to_string(),
            "event at (40000, 0) exceeds dv-processing's int16 coordinates"
        );
    }
}
