//! Rendering in parallel blocks of image rows. Every pixel is computed by the same code
//! whatever block it falls in, so the frame is bit-identical for any thread count.

use std::ops::Range;

/// Environment variable that pins the renderer's thread count (1 = render on the caller).
pub const THREADS_ENV: &str = "FLOWGRASP_SIM_THREADS";

/// The thread count from `THREADS_ENV`, else the machine's cores (at most 4: beyond that the
/// spawns cost more than a 346 x 260 frame gains).
pub fn default_threads() -> usize {
    std::env::var(THREADS_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
                .min(4)
        })
}

/// `height` rows cut into at most `threads` contiguous blocks of near-equal size.
pub fn blocks(height: usize, threads: usize) -> Vec<Range<usize>> {
    let count = threads.clamp(1, height.max(1));
    (0..count)
        .map(|k| (k * height / count)..((k + 1) * height / count))
        .collect()
}

/// `data` (row-major, `width` per row) cut at the `blocks` boundaries.
pub fn split<'a, T>(
    mut data: &'a mut [T],
    width: usize,
    blocks: &[Range<usize>],
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(blocks.len());
    for rows in blocks {
        let (head, tail) = data.split_at_mut(rows.len() * width);
        out.push(head);
        data = tail;
    }
    out
}

/// Runs the jobs, all but the first on scoped threads, the first on the caller; results in
/// job order.
pub fn run<T: Send>(jobs: Vec<impl FnOnce() -> T + Send>) -> Vec<T> {
    let mut jobs = jobs.into_iter();
    let Some(first) = jobs.next() else {
        return Vec::new();
    };
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs.map(|job| scope.spawn(job)).collect();
        let mut out = vec![first()];
        for handle in handles {
            match handle.join() {
                Ok(value) => out.push(value),
                // A panicking render job is a bug in the renderer: pass it on unchanged.
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_every_row_once() {
        assert_eq!(blocks(10, 3), vec![0..3, 3..6, 6..10]);
        assert_eq!(blocks(2, 4), vec![0..1, 1..2]);
        assert_eq!(blocks(5, 0), vec![0..5]);
        let mut data: Vec<u32> = (0..12).collect();
        let parts = split(&mut data, 2, &blocks(6, 4));
        let lens: Vec<usize> = parts.iter().map(|p| p.len()).collect();
        assert_eq!(lens, vec![2, 4, 2, 4]);
        assert_eq!(*parts[1], [2, 3, 4, 5]);
    }

    #[test]
    fn run_keeps_job_order() {
        let jobs: Vec<_> = (0..5).map(|k| move || k * k).collect();
        assert_eq!(run(jobs), vec![0, 1, 4, 9, 16]);
    }
}
