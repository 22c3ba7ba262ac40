//! Small helpers for deterministic data parallelism over particles.
//!
//! Work is split by rayon over particle ranges; each particle's result is computed by one task
//! in a fixed order, so results are bitwise identical whatever the number of threads. Each
//! handle owns its pool ([`thread_pool`]); nothing here touches a global pool setting.

use crate::error::{Error, Result};

/// The largest number of worker threads a pool may have.
pub const MAX_THREADS: usize = 256;

/// Resolves a requested thread count: 0 means every core the process may use.
pub fn resolve_threads(threads: usize) -> Result<usize> {
    let n = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    if n > MAX_THREADS {
        return Err(Error::InvalidArgument(format!(
            "thread count {threads} exceeds the limit of {MAX_THREADS}"
        )));
    }
    Ok(n)
}

/// A pool with exactly `threads` (>= 1) worker threads, named `mrisph-<k>`.
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("mrisph-{i}"))
        .build()
        .map_err(|e| Error::InvalidArgument(format!("cannot start {threads} threads: {e}")))
}

/// Particles handled sequentially by one task before splitting further.
const GRAIN: usize = 256;

/// Calls `f(i, row_i, item_i)` for every row of a CSR-like layout in parallel.
///
/// `offsets` has one entry more than there are rows; row `i` is `data[offsets[i]..offsets[i+1]]`
/// (with `offsets[0]` subtracted) and `per_row[i]` is its own item.
pub fn for_each_row_mut<T, U, F>(offsets: &[usize], data: &mut [T], per_row: &mut [U], f: &F)
where
    T: Send,
    U: Send,
    F: Fn(usize, &mut [T], &mut U) + Sync,
{
    let rows = per_row.len();
    assert_eq!(
        offsets.len(),
        rows + 1,
        "offsets must have one entry per row plus one"
    );
    assert_eq!(
        data.len(),
        offsets[rows] - offsets[0],
        "data must match the offsets"
    );
    split(0, rows, offsets, data, per_row, f);
}

fn split<T, U, F>(lo: usize, hi: usize, offsets: &[usize], data: &mut [T], per_row: &mut [U], f: &F)
where
    T: Send,
    U: Send,
    F: Fn(usize, &mut [T], &mut U) + Sync,
{
    let base = offsets[lo];
    if hi - lo <= GRAIN {
        let mut rest = data;
        for (i, item) in (lo..hi).zip(per_row.iter_mut()) {
            let (row, tail) = rest.split_at_mut(offsets[i + 1] - offsets[i]);
            rest = tail;
            f(i, row, item);
        }
        return;
    }
    let mid = lo + (hi - lo) / 2;
    let (data_lo, data_hi) = data.split_at_mut(offsets[mid] - base);
    let (rows_lo, rows_hi) = per_row.split_at_mut(mid - lo);
    rayon::join(
        || split(lo, mid, offsets, data_lo, rows_lo, f),
        || split(mid, hi, offsets, data_hi, rows_hi, f),
    );
}

/// One block's slices of the D columns and its items, for [`update_vectors`].
type BlockParts<'a, T> = (Vec<&'a mut [f64]>, Option<&'a mut [T]>);

/// Particles per task of [`update_vectors`].
const VECTOR_BLOCK: usize = 1024;

/// Updates a per-particle vector field stored as one column per axis (`columns`, D of them, of
/// equal length) in parallel: `f(i, &mut v_i, &mut extra_i)` gets particle i's vector (read from
/// the columns and written back after the call) and its own item of `extra` (empty, or one per
/// particle); returns the sum of what `f` returns. Each particle is handled by one task.
pub fn update_vectors<S, T, F>(columns: &mut [Vec<f64>], extra: &mut [T], f: F) -> usize
where
    S: crate::space::Space,
    T: Send,
    F: Fn(usize, &mut S::Vector, Option<&mut T>) -> usize + Sync,
{
    assert_eq!(columns.len(), S::D, "one column per axis");
    let n = columns[0].len();
    assert!(
        columns.iter().all(|c| c.len() == n) && (extra.is_empty() || extra.len() == n),
        "columns and items must have one entry per particle"
    );
    let blocks = n.div_ceil(VECTOR_BLOCK);
    let mut parts: Vec<BlockParts<'_, T>> = (0..blocks)
        .map(|_| (Vec::with_capacity(S::D), None))
        .collect();
    for column in columns.iter_mut() {
        for (b, chunk) in column.chunks_mut(VECTOR_BLOCK).enumerate() {
            parts[b].0.push(chunk);
        }
    }
    if !extra.is_empty() {
        for (b, chunk) in extra.chunks_mut(VECTOR_BLOCK).enumerate() {
            parts[b].1 = Some(chunk);
        }
    }
    use rayon::prelude::*;
    parts
        .par_iter_mut()
        .enumerate()
        .map(|(b, (slices, items))| {
            let mut total = 0;
            for k in 0..slices[0].len() {
                let mut v = S::vector(|d| slices[d][k]);
                let item = items.as_mut().map(|items| &mut items[k]);
                total += f(b * VECTOR_BLOCK + k, &mut v, item);
                for d in 0..S::D {
                    slices[d][k] = v[d];
                }
            }
            total
        })
        .sum()
}

/// Turns per-row counts into offsets (an exclusive prefix sum with the total appended).
pub fn counts_to_offsets(counts: &[usize], offsets: &mut Vec<usize>) {
    offsets.clear();
    offsets.reserve(counts.len() + 1);
    let mut total = 0usize;
    offsets.push(0);
    for &c in counts {
        total += c;
        offsets.push(total);
    }
}

/// Partial sums of [`sparse_dot`].
const SPARSE_LANES: usize = 4;

/// The sparse dot product sum_k values[k] x[index(columns[k])] with [`SPARSE_LANES`] partial
/// sums added in a fixed order at the end: the products are independent, so the additions
/// overlap instead of each waiting for the one before (the latency of one addition per entry
/// bounds a single running sum). The result depends only on the row, never on the threads.
#[inline]
pub(crate) fn sparse_dot<C: Copy>(
    values: &[f64],
    columns: &[C],
    x: &[f64],
    index: impl Fn(C) -> usize,
) -> f64 {
    debug_assert_eq!(values.len(), columns.len());
    let mut acc = [0.0; SPARSE_LANES];
    let split = values.len() - values.len() % SPARSE_LANES;
    for (v, c) in values[..split]
        .chunks_exact(SPARSE_LANES)
        .zip(columns[..split].chunks_exact(SPARSE_LANES))
    {
        for l in 0..SPARSE_LANES {
            acc[l] += v[l] * x[index(c[l])];
        }
    }
    let mut tail = 0.0;
    for (v, &c) in values[split..].iter().zip(&columns[split..]) {
        tail += v * x[index(c)];
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four partial sums give the plain sum to round-off, on row lengths around the
    /// lanes (0 to 9 entries: tails alone, whole chunks, both). Measured: 6.1e-17 at
    /// most, relative to the sum of the terms' magnitudes; bound 2e-16.
    #[test]
    fn sparse_dot_is_the_plain_sum() {
        let x: Vec<f64> = (0..50).map(|k| (0.37 * k as f64).sin() + 1.5).collect();
        for len in 0..10 {
            let values: Vec<f64> = (0..len).map(|k| (1.3 * k as f64 + 0.2).cos()).collect();
            let columns: Vec<u32> = (0..len).map(|k| (7 * k % 50) as u32).collect();
            let plain: f64 = values
                .iter()
                .zip(&columns)
                .map(|(v, &c)| v * x[c as usize])
                .sum();
            let lanes = sparse_dot(&values, &columns, &x, |c| c as usize);
            // Relative to the sum of the magnitudes (the terms have both signs).
            let size: f64 = values
                .iter()
                .zip(&columns)
                .map(|(v, &c)| (v * x[c as usize]).abs())
                .sum();
            assert!(
                (lanes - plain).abs() <= 2e-16 * size,
                "{len}: {lanes} vs {plain}"
            );
        }
    }

    #[test]
    fn rows_are_visited_once_with_their_items() {
        let counts: Vec<usize> = (0..1000).map(|i| i % 7).collect();
        let mut offsets = Vec::new();
        counts_to_offsets(&counts, &mut offsets);
        let mut data = vec![0usize; offsets[1000]];
        let mut items = vec![0usize; 1000];
        for_each_row_mut(&offsets, &mut data, &mut items, &|i, row, item| {
            *item = row.len();
            row.iter_mut().for_each(|v| *v = i);
        });
        assert_eq!(items, counts);
        for i in 0..1000 {
            assert!(data[offsets[i]..offsets[i + 1]].iter().all(|&v| v == i));
        }
    }
}
