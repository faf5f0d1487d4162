//! The order in which paper lighting draws the billboards of every drawn cloud: one order
//! across clouds, so that where clouds overlap on screen each pixel blends their billboards by
//! distance, as one cloud's are, whatever the clouds' centres say.
//!
//! Each cloud's billboards are sorted for the camera in its own buffer (`cloud_resources.rs`);
//! this merges those sorted lists into *runs*, each a range of one cloud's buffer drawn with one
//! draw call. Clouds whose screen rectangles touch no other's are drawn whole, in one run: only
//! where pixels are shared does the order between clouds matter, and only there do their
//! billboards interleave. A pure CPU value, tested without a GPU.

use std::ops::Range;

/// One draw: billboards `range` of drawn cloud `cloud`'s sorted buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Run {
    /// The index of the cloud among the frame's drawn clouds.
    pub cloud: usize,
    /// Billboards of its sorted buffer, in the order of that buffer.
    pub range: Range<u32>,
}

/// One drawn cloud's part in the order: its billboards' sort keys as its buffer holds them,
/// back to front (largest first; distance squared from the eye, or depth along the view axis),
/// and the target pixels its box covers (x, y, width, height; `None`: all of them).
#[derive(Clone, Copy, Debug)]
pub struct CloudKeys<'a> {
    /// Sort keys, back to front.
    pub keys: &'a [f32],
    /// Screen rectangle, or `None` for the whole target.
    pub rect: Option<[u32; 4]>,
}

/// Every cloud's billboards back to front, as runs: clouds that share pixels (their rectangles
/// overlap, directly or through others) are merged by key, ties kept in the clouds' order and
/// then their buffers'; groups that share none follow each other whole, in the order of their
/// first cloud.
pub fn back_to_front(clouds: &[CloudKeys<'_>]) -> Vec<Run> {
    let groups = overlap_groups(clouds);
    let mut runs = Vec::new();
    let mut merged: Vec<(f32, usize, u32)> = Vec::new();
    for group in groups {
        if let [cloud] = group[..] {
            push(&mut runs, cloud, 0..clouds[cloud].keys.len() as u32);
            continue;
        }
        merged.clear();
        for &cloud in &group {
            merged.extend(
                clouds[cloud]
                    .keys
                    .iter()
                    .enumerate()
                    .map(|(i, &key)| (key, cloud, i as u32)),
            );
        }
        // Stable: equal keys keep the clouds' order, and each cloud's billboards their own.
        merged.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(_, cloud, i) in &merged {
            push(&mut runs, cloud, i..i + 1);
        }
    }
    runs
}

/// The reverse of `back_to_front` runs, in front-to-back buffers: each cloud's buffer holds its
/// billboards in exactly the reverse order, `counts[cloud]` of them.
pub fn reversed(runs: &[Run], counts: &[u32]) -> Vec<Run> {
    runs.iter()
        .rev()
        .map(|run| {
            let n = counts[run.cloud];
            Run {
                cloud: run.cloud,
                range: n - run.range.end..n - run.range.start,
            }
        })
        .collect()
}

/// `runs` cut into batches of at most `batch_size` billboards (at least 1), counted across
/// clouds: a run that crosses a batch's end is split there.
pub fn batches(runs: &[Run], batch_size: u32) -> Vec<Vec<Run>> {
    let batch_size = batch_size.max(1);
    let mut batches: Vec<Vec<Run>> = Vec::new();
    let mut room = 0;
    for run in runs {
        let mut start = run.range.start;
        while start < run.range.end {
            if room == 0 {
                batches.push(Vec::new());
                room = batch_size;
            }
            let end = run.range.end.min(start + room);
            if let Some(batch) = batches.last_mut() {
                push(batch, run.cloud, start..end);
            }
            room -= end - start;
            start = end;
        }
    }
    batches
}

/// Appends `range` of `cloud`, joined to the last run where it continues it.
fn push(runs: &mut Vec<Run>, cloud: usize, range: Range<u32>) {
    if range.is_empty() {
        return;
    }
    if let Some(last) = runs.last_mut() {
        if last.cloud == cloud && last.range.end == range.start {
            last.range.end = range.end;
            return;
        }
    }
    runs.push(Run { cloud, range });
}

/// The clouds in groups that share no pixels with each other: connected through overlapping
/// rectangles, each group in the clouds' order, the groups in the order of their first cloud.
fn overlap_groups(clouds: &[CloudKeys<'_>]) -> Vec<Vec<usize>> {
    connected(clouds.len(), |a, b| {
        rects_overlap(clouds[a].rect, clouds[b].rect)
    })
}

/// Items `0..n` in groups connected by `linked` (directly or through others), each group in
/// ascending order, the groups in the order of their first item.
pub(crate) fn connected(n: usize, linked: impl Fn(usize, usize) -> bool) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for a in 0..n {
        for b in a + 1..n {
            if linked(a, b) {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of_root = vec![usize::MAX; n];
    for item in 0..n {
        let r = root(&mut parent, item);
        if group_of_root[r] == usize::MAX {
            group_of_root[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[group_of_root[r]].push(item);
    }
    groups
}

/// Whether two screen rectangles (x, y, width, height; `None`: everything) share a pixel.
pub(crate) fn rects_overlap(a: Option<[u32; 4]>, b: Option<[u32; 4]>) -> bool {
    let (Some([ax, ay, aw, ah]), Some([bx, by, bw, bh])) = (a, b) else {
        return true;
    };
    let apart = |a0: u32, a1: u32, b0: u32, b1: u32| a0 >= b1 || b0 >= a1;
    aw > 0
        && ah > 0
        && bw > 0
        && bh > 0
        && !apart(ax, ax + aw, bx, bx + bw)
        && !apart(ay, ay + ah, by, by + bh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(cloud: usize, range: Range<u32>) -> Run {
        Run { cloud, range }
    }

    #[test]
    fn one_cloud_is_one_run_of_all_its_billboards() {
        let keys = [9.0, 5.0, 1.0];
        let runs = back_to_front(&[CloudKeys {
            keys: &keys,
            rect: None,
        }]);
        assert_eq!(runs, vec![run(0, 0..3)]);
        assert_eq!(reversed(&runs, &[3]), vec![run(0, 0..3)]);
    }

    #[test]
    fn overlapping_clouds_interleave_by_key_and_apart_ones_stay_whole() {
        // Clouds 0 and 1 overlap on screen and in depth; cloud 2 is elsewhere on screen at
        // depths between theirs.
        let (a, b, c) = ([10.0, 6.0, 2.0], [8.0, 7.0, 1.0], [9.0, 3.0]);
        let clouds = [
            CloudKeys {
                keys: &a,
                rect: Some([0, 0, 10, 10]),
            },
            CloudKeys {
                keys: &b,
                rect: Some([5, 5, 10, 10]),
            },
            CloudKeys {
                keys: &c,
                rect: Some([40, 0, 10, 10]),
            },
        ];
        let runs = back_to_front(&clouds);
        assert_eq!(
            runs,
            vec![
                run(0, 0..1), // 10
                run(1, 0..2), // 8, 7
                run(0, 1..3), // 6, 2
                run(1, 2..3), // 1
                run(2, 0..2), // cloud 2 whole
            ]
        );
        // Every billboard exactly once, keys never rising within the overlapping group.
        let seen: Vec<f32> = runs[..4]
            .iter()
            .flat_map(|r| {
                let keys = [&a[..], &b[..]][r.cloud];
                r.range.clone().map(move |i| keys[i as usize])
            })
            .collect();
        assert_eq!(seen, vec![10.0, 8.0, 7.0, 6.0, 2.0, 1.0]);
        // Front to back: the same billboards in the reverse order, in reversed buffers.
        let front = reversed(&runs, &[3, 3, 2]);
        assert_eq!(
            front,
            vec![
                run(2, 0..2),
                run(1, 0..1),
                run(0, 0..2),
                run(1, 1..3),
                run(0, 2..3),
            ]
        );
    }

    #[test]
    fn clouds_touching_only_through_a_third_are_one_group() {
        let (a, b, c) = ([3.0], [2.0], [1.0]);
        let rects = [[0, 0, 10, 10], [9, 0, 10, 10], [18, 0, 10, 10]];
        let clouds: Vec<CloudKeys> = [&a, &b, &c]
            .iter()
            .zip(rects)
            .map(|(keys, rect)| CloudKeys {
                keys: &keys[..],
                rect: Some(rect),
            })
            .collect();
        assert_eq!(overlap_groups(&clouds), vec![vec![0, 1, 2]]);
        // Edges that only meet do not overlap; an empty rectangle overlaps nothing.
        assert!(!rects_overlap(Some([0, 0, 10, 10]), Some([10, 0, 10, 10])));
        assert!(!rects_overlap(Some([0, 0, 0, 10]), Some([0, 0, 10, 10])));
        assert!(rects_overlap(None, Some([3, 3, 1, 1])));
    }

    #[test]
    fn batches_count_billboards_across_clouds() {
        let runs = vec![run(0, 0..5), run(1, 0..2), run(0, 5..6)];
        assert_eq!(
            batches(&runs, 4),
            vec![
                vec![run(0, 0..4)],
                vec![run(0, 4..5), run(1, 0..2), run(0, 5..6)],
            ]
        );
        assert_eq!(
            batches(&runs, 0).len(),
            8,
            "a batch of at least one billboard"
        );
        assert_eq!(batches(&[], 8), Vec::<Vec<Run>>::new());
    }
}
