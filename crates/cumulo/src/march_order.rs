//! The order in which physical lighting marches a sky's clouds into the radiance image, so that
//! where clouds overlap on screen each ray gathers the nearer in front.
//!
//! Each march blends over what the marches before it left, so the clouds must go far to near
//! along every ray they share. Two cases:
//! - **Boxes that do not meet** are separated by a plane along one axis (two boxes apart are
//!   apart along x, y or z). Every ray that meets both meets first the one on the eye's side
//!   of that plane, whatever their centres say: a large box whose centre is far can still be in
//!   front of a small one whose centre is near. Those clouds are ordered by that rule, ties and
//!   cycles by the centres' order.
//! - **Boxes that meet** (clouds that interpenetrate) have no order: a ray can pass through one,
//!   then both, then the other. They are marched *jointly*, in one march that takes every
//!   member's own steps in the order of their distance along the ray, so that where the boxes
//!   overlap the members' slabs interleave ([`MAX_JOINT`] at most; a larger cluster is cut into
//!   joint marches of neighbours in the centres' order, the one approximation left).
//!
//! Only clouds whose screen rectangles share pixels constrain each other. A pure CPU value,
//! tested without a GPU.

use glam::Vec3;

use crate::billboard_order::{connected, rects_overlap};

/// The most clouds one joint march samples (its pass binds two grids for each).
pub const MAX_JOINT: usize = 8;

/// One drawn cloud's part in the order: its box in world units and the target pixels it covers
/// (x, y, width, height; `None`: all of them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchCloud {
    /// The box's low corner.
    pub bounds_min: Vec3,
    /// The box's high corner.
    pub bounds_max: Vec3,
    /// Screen rectangle, or `None` for the whole target.
    pub rect: Option<[u32; 4]>,
}

/// Where the view's rays come from: a perspective camera's eye, or an orthographic camera's
/// direction of view (every ray runs along it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Viewpoint {
    /// Rays start at this point.
    Eye(Vec3),
    /// Rays run along this direction.
    Along(Vec3),
}

/// The marches of `clouds` (given far to near by centre), back to front: each entry is one
/// march, of one cloud or of up to [`MAX_JOINT`] interpenetrating clouds jointly (indices into
/// `clouds`, ascending).
pub fn back_to_front(clouds: &[MarchCloud], view: Viewpoint) -> Vec<Vec<usize>> {
    let marches = joint_marches(clouds);
    let n = marches.len();
    // in_front_of[g] lists the marches in front of g on some ray: they must come after it.
    let mut in_front_of: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut waiting = vec![0usize; n];
    for g in 0..n {
        for h in g + 1..n {
            match front(clouds, &marches[g], &marches[h], view) {
                Some(true) => {
                    in_front_of[h].push(g);
                    waiting[g] += 1;
                }
                Some(false) => {
                    in_front_of[g].push(h);
                    waiting[h] += 1;
                }
                None => {}
            }
        }
    }
    // Kahn's order: of the marches nothing still behind them waits for, the first in the
    // centres' order; on a cycle (which boxes can make), the first left in that order.
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let next = (0..n)
            .find(|&g| !done[g] && waiting[g] == 0)
            .or_else(|| (0..n).find(|&g| !done[g]));
        let Some(g) = next else { break };
        done[g] = true;
        for &h in &in_front_of[g] {
            waiting[h] = waiting[h].saturating_sub(1);
        }
        order.push(g);
    }
    order.into_iter().map(|g| marches[g].clone()).collect()
}

/// The clouds in marches: clusters of clouds whose boxes meet and whose rectangles share pixels
/// (directly or through others), each cut into runs of at most [`MAX_JOINT`] in the clouds'
/// order; the marches in the order of their first cloud.
fn joint_marches(clouds: &[MarchCloud]) -> Vec<Vec<usize>> {
    let clusters = connected(clouds.len(), |a, b| {
        boxes_meet(&clouds[a], &clouds[b]) && rects_overlap(clouds[a].rect, clouds[b].rect)
    });
    let mut marches: Vec<Vec<usize>> = clusters
        .iter()
        .flat_map(|cluster| cluster.chunks(MAX_JOINT).map(<[usize]>::to_vec))
        .collect();
    marches.sort_by_key(|m| m[0]);
    marches
}

/// Whether march `g` is in front of march `h` on the rays they share (`Some(true)`), behind
/// (`Some(false)`), or neither is known (`None`: no pixels shared, or boxes that meet): the
/// verdict of their members' pairs whose rectangles share pixels and whose boxes are apart, by
/// majority.
fn front(clouds: &[MarchCloud], g: &[usize], h: &[usize], view: Viewpoint) -> Option<bool> {
    let mut votes = 0i32;
    for &a in g {
        for &b in h {
            if !rects_overlap(clouds[a].rect, clouds[b].rect) {
                continue;
            }
            match in_front(&clouds[a], &clouds[b], view) {
                Some(true) => votes += 1,
                Some(false) => votes -= 1,
                None => {}
            }
        }
    }
    (votes != 0).then_some(votes > 0)
}

/// Whether box `a` is in front of box `b` on every ray that meets both: `None` where the boxes
/// meet, or where no ray meets both (the eye between them along their separating axis).
pub fn in_front(a: &MarchCloud, b: &MarchCloud, view: Viewpoint) -> Option<bool> {
    for k in 0..3 {
        // The separating planes lie in [low_max, high_min] along axis k, `a` on the low side
        // where `a_low`.
        let (a_low, low_max, high_min) = if a.bounds_max[k] <= b.bounds_min[k] {
            (true, a.bounds_max[k], b.bounds_min[k])
        } else if b.bounds_max[k] <= a.bounds_min[k] {
            (false, b.bounds_max[k], a.bounds_min[k])
        } else {
            continue;
        };
        // Whether rays meet the low side's box first.
        let low_first = match view {
            Viewpoint::Eye(eye) if eye[k] <= low_max => true,
            Viewpoint::Eye(eye) if eye[k] >= high_min => false,
            Viewpoint::Along(direction) if direction[k] > 0.0 => true,
            Viewpoint::Along(direction) if direction[k] < 0.0 => false,
            // The eye in the gap between the planes, or rays parallel to them: no ray meets
            // both across this axis; another axis may still separate them.
            _ => continue,
        };
        return Some(low_first == a_low);
    }
    None
}

/// Whether two boxes share volume (touching faces do not).
fn boxes_meet(a: &MarchCloud, b: &MarchCloud) -> bool {
    a.bounds_min.cmplt(b.bounds_max).all() && b.bounds_min.cmplt(a.bounds_max).all()
}

/// The screen rectangle covering every rectangle of `rects` (`None`: the whole target, where
/// any is or none is given).
pub fn union_rect(rects: impl IntoIterator<Item = Option<[u32; 4]>>) -> Option<[u32; 4]> {
    let mut rects = rects.into_iter();
    let first = rects.next()??;
    rects.try_fold(first, |[x, y, w, h], rect| {
        let [rx, ry, rw, rh] = rect?;
        let (x0, y0) = (x.min(rx), y.min(ry));
        let (x1, y1) = ((x + w).max(rx + rw), (y + h).max(ry + rh));
        Some([x0, y0, x1 - x0, y1 - y0])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(min: [f32; 3], max: [f32; 3], rect: Option<[u32; 4]>) -> MarchCloud {
        MarchCloud {
            bounds_min: Vec3::from(min),
            bounds_max: Vec3::from(max),
            rect,
        }
    }

    const ALL: Option<[u32; 4]> = None;

    #[test]
    fn a_large_box_far_by_centre_but_in_front_is_marched_last() {
        // The eye at the origin looks down -z. A long box spans x in [-2, 60] at z in
        // [-8, -2]; a small one sits behind its near end at z in [-12, -9]. The long box's
        // centre is the farther, yet it is in front wherever both are on screen.
        let long = cloud([-2.0, -1.0, -8.0], [60.0, 1.0, -2.0], ALL);
        let small = cloud([-1.0, -1.0, -12.0], [1.0, 1.0, -9.0], ALL);
        let eye = Vec3::ZERO;
        let centre = |c: &MarchCloud| ((c.bounds_min + c.bounds_max) * 0.5).distance(eye);
        assert!(
            centre(&long) > centre(&small),
            "the long box's centre is the farther"
        );
        // Given far to near by centre (long first), the small box behind is marched first.
        let order = back_to_front(&[long, small], Viewpoint::Eye(eye));
        assert_eq!(order, vec![vec![1], vec![0]]);
        assert_eq!(in_front(&long, &small, Viewpoint::Eye(eye)), Some(true));
        assert_eq!(in_front(&small, &long, Viewpoint::Eye(eye)), Some(false));
    }

    #[test]
    fn the_order_follows_the_eye_across_the_separating_plane() {
        let a = cloud([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], ALL);
        let b = cloud([3.0, 0.0, 0.0], [4.0, 1.0, 1.0], ALL);
        let view = |x: f32| Viewpoint::Eye(Vec3::new(x, 0.5, 0.5));
        assert_eq!(in_front(&a, &b, view(-5.0)), Some(true));
        assert_eq!(in_front(&a, &b, view(9.0)), Some(false));
        // Between them no ray meets both.
        assert_eq!(in_front(&a, &b, view(2.0)), None);
        // Orthographic: by the direction of view.
        assert_eq!(in_front(&a, &b, Viewpoint::Along(Vec3::X)), Some(true));
        assert_eq!(in_front(&a, &b, Viewpoint::Along(-Vec3::X)), Some(false));
        assert_eq!(in_front(&a, &b, Viewpoint::Along(Vec3::Y)), None);
        // Given in either order, the marches come out far to near.
        let from_right = Viewpoint::Eye(Vec3::new(9.0, 0.5, 0.5));
        assert_eq!(back_to_front(&[a, b], from_right), vec![vec![0], vec![1]]);
        assert_eq!(back_to_front(&[b, a], from_right), vec![vec![1], vec![0]]);
    }

    #[test]
    fn boxes_that_meet_are_marched_jointly_and_apart_on_screen_they_are_not() {
        let a = cloud([0.0; 3], [2.0; 3], Some([0, 0, 10, 10]));
        let b = cloud([1.0; 3], [3.0; 3], Some([5, 5, 10, 10]));
        let eye = Viewpoint::Eye(Vec3::splat(-10.0));
        assert_eq!(back_to_front(&[a, b], eye), vec![vec![0, 1]]);
        assert_eq!(in_front(&a, &b, eye), None);
        // The same boxes on pixels they do not share: two marches, in the given order.
        let b_apart = MarchCloud {
            rect: Some([20, 20, 5, 5]),
            ..b
        };
        assert_eq!(back_to_front(&[a, b_apart], eye), vec![vec![0], vec![1]]);
        // Touching faces do not meet: two marches, `a` (the nearer) last.
        let c = cloud([2.0, 0.0, 0.0], [4.0, 2.0, 2.0], ALL);
        assert_eq!(back_to_front(&[a, c], eye), vec![vec![1], vec![0]]);
        assert_eq!(union_rect([a.rect, b.rect]), Some([0, 0, 15, 15]));
        assert_eq!(union_rect([a.rect, c.rect]), None);
    }

    #[test]
    fn a_cluster_larger_than_a_joint_march_is_cut_in_the_centres_order() {
        // MAX_JOINT + 2 boxes in a row, each meeting the next.
        let n = MAX_JOINT + 2;
        let clouds: Vec<MarchCloud> = (0..n)
            .map(|i| {
                let x = (n - 1 - i) as f32 * 1.5;
                cloud([x, 0.0, 0.0], [x + 2.0, 1.0, 1.0], ALL)
            })
            .collect();
        let order = back_to_front(&clouds, Viewpoint::Eye(Vec3::new(-20.0, 0.5, 0.5)));
        let first: Vec<usize> = (0..MAX_JOINT).collect();
        assert_eq!(order, vec![first, vec![MAX_JOINT, MAX_JOINT + 1]]);
        let flat: Vec<usize> = order.concat();
        assert_eq!(flat, (0..n).collect::<Vec<_>>(), "every cloud marched once");
    }

    #[test]
    fn a_wall_of_boxes_keeps_every_cloud_once_and_in_an_order_the_eye_agrees_with() {
        // A 5 x 5 grid of apart boxes seen from a corner: every pair that shares pixels
        // is marched far to near.
        let mut clouds = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                let (x, z) = (i as f32 * 3.0, j as f32 * 3.0);
                clouds.push(cloud([x, 0.0, z], [x + 2.0, 2.0, z + 2.0], ALL));
            }
        }
        let eye = Vec3::new(-4.0, 1.0, -7.0);
        // Given near to far by centre, the worst start.
        clouds.sort_by(|a, b| {
            let d = |c: &MarchCloud| ((c.bounds_min + c.bounds_max) * 0.5).distance(eye);
            d(a).total_cmp(&d(b))
        });
        let order: Vec<usize> = back_to_front(&clouds, Viewpoint::Eye(eye)).concat();
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..25).collect::<Vec<_>>());
        for (i, &a) in order.iter().enumerate() {
            for &b in &order[i + 1..] {
                assert_ne!(
                    in_front(&clouds[a], &clouds[b], Viewpoint::Eye(eye)),
                    Some(true),
                    "cloud {a} marched before cloud {b} is in front of it"
                );
            }
        }
    }
}
