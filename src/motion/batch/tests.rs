//! The slot and residency bookkeeping of [`TrackBatch`]: what each edit does to the device
//! slot (`origin`), the stale-covariance mark and the patched-mean mark, checked on the host
//! (the GPU backend that reads them has its own tests in `tests/resident_state.rs`).

use super::*;
use crate::motion::XyahParams;

fn batch(n: usize) -> TrackBatch {
    let mut b = TrackBatch::new(MotionModel::Xyah(XyahParams::default()));
    for k in 0..n {
        let f = k as f32;
        assert_eq!(b.push([10.0 * f, 5.0 * f, 20.0 + f, 40.0 + 2.0 * f]), k);
    }
    b
}

/// Marks slot `i` as held by device slot `dev`, with the given stale and patched marks.
fn place(b: &mut TrackBatch, i: usize, dev: u32, stale: bool, patched: bool) {
    let (res, _, _) = b.resident_parts();
    res.origin[i] = dev;
    res.stale[i] = stale;
    res.patched[i] = patched;
}

fn marks(b: &mut TrackBatch) -> (Vec<u32>, Vec<bool>, Vec<bool>) {
    let (res, _, _) = b.resident_parts();
    (res.origin.clone(), res.stale.clone(), res.patched.clone())
}

#[test]
fn push_starts_on_the_host_and_len_counts_slots() {
    let mut b = batch(0);
    assert!(b.is_empty());
    assert_eq!(b.len(), 0);
    let mut b3 = batch(3);
    assert!(!b3.is_empty());
    assert_eq!(b3.len(), 3);
    assert_eq!(
        marks(&mut b3),
        (vec![HOST; 3], vec![false; 3], vec![false; 3])
    );
    assert_eq!(marks(&mut b), (vec![], vec![], vec![]));
    assert_eq!(b3.model(), &MotionModel::Xyah(XyahParams::default()));
    // The whole-batch views are the slots in order.
    let (m, c): (Vec<_>, Vec<_>) = (0..3).map(|i| (*b3.mean(i), *b3.cov(i))).unzip();
    assert_eq!((b3.means(), b3.covs()), (&m[..], &c[..]));
    assert_ne!(c[0], c[1]);
}

#[test]
fn swap_remove_moves_the_last_slot_with_its_marks() {
    let mut b = batch(4);
    place(&mut b, 3, 7, true, true);
    let (m3, c3) = (*b.mean(3), b.covs[3]);
    b.swap_remove(1);
    assert_eq!(b.len(), 3);
    assert_eq!(*b.mean(1), m3);
    assert_eq!(b.covs[1], c3);
    assert_eq!(
        marks(&mut b),
        (
            vec![HOST, 7, HOST],
            vec![false, true, false],
            vec![false, true, false]
        )
    );
    b.swap_remove(3);
    assert_eq!(b.len(), 3, "out of range is ignored");
    b.swap_remove(2);
    assert_eq!(b.len(), 2, "the last slot itself can go");
}

#[test]
fn retain_moves_kept_runs_with_their_marks_and_set_state_takes_a_slot_back_to_the_host() {
    let mut b = batch(7);
    for i in 0..7 {
        place(&mut b, i, 10 + i as u32, i % 2 == 0, i % 3 == 0);
    }
    let before: Vec<_> = (0..7).map(|i| (*b.mean(i), b.covs[i])).collect();
    // Runs of kept slots after a removed one, a removed last slot, a missing flag (kept).
    b.retain(&[true, false, true, true, false, true]);
    let kept = [0, 2, 3, 5, 6];
    assert_eq!(b.len(), kept.len());
    let (origin, stale, patched) = marks(&mut b);
    for (w, &r) in kept.iter().enumerate() {
        assert_eq!(*b.mean(w), before[r].0, "slot {w} holds slot {r}");
        // A covariance the device holds newer stays behind: only the host's current ones move.
        if r % 2 != 0 {
            assert_eq!(b.covs[w], before[r].1, "covariance of slot {w} (was {r})");
        }
        let want = (10 + r as u32, r % 2 == 0, r % 3 == 0);
        assert_eq!((origin[w], stale[w], patched[w]), want, "marks of slot {r}");
    }
    // Long runs of current covariances, after a device-held one and alone, move whole.
    for held in [Some(2), None] {
        let mut long = batch(9);
        if let Some(i) = held {
            place(&mut long, i, 5, true, false);
        }
        let before: Vec<_> = (0..9).map(|i| long.covs[i]).collect();
        long.retain(&[false]);
        for w in (0..8).filter(|&w| Some(w + 1) != held) {
            assert_eq!(long.covs[w], before[w + 1], "covariance of slot {w}");
        }
    }
    b.retain(&[]);
    assert_eq!(b.len(), kept.len(), "no flags keep every slot");
    let (mean, cov) = ([1.0; 8], [2.0; 64]);
    b.set_state(2, mean, cov);
    assert_eq!((*b.mean(2), *b.cov(2)), (mean, cov));
    let (origin, stale, patched) = marks(&mut b);
    assert_eq!((origin[2], stale[2], patched[2]), (HOST, false, false));
    assert_eq!((origin[0], stale[0], patched[0]), (10, true, true));
    b.retain(&[false; 5]);
    assert!(b.is_empty());
    assert_eq!(marks(&mut b), (vec![], vec![], vec![]));
}

#[test]
fn truncate_keeps_the_first_slots_and_their_marks() {
    let mut b = batch(4);
    place(&mut b, 1, 9, true, false);
    let m1 = *b.mean(1);
    b.truncate(2);
    assert_eq!(b.len(), 2);
    assert_eq!(*b.mean(1), m1);
    assert_eq!(
        marks(&mut b),
        (vec![HOST, 9], vec![false, true], vec![false, false])
    );
}

#[test]
fn cov_on_host_follows_the_stale_mark() {
    let mut b = batch(2);
    place(&mut b, 1, 0, true, false);
    assert!(b.cov_on_host(0));
    assert!(!b.cov_on_host(1));
    assert!(b.cov_on_host(5), "no slot: nothing is on the device");
}

#[test]
fn mean_mut_patches_a_device_slot_and_takes_a_host_slot_back() {
    let mut b = batch(2);
    place(&mut b, 0, 3, true, false);
    place(&mut b, 1, 4, false, false);
    b.mean_mut(0)[0] = -1.0;
    b.mean_mut(1)[0] = -2.0;
    assert_eq!((b.mean(0)[0], b.mean(1)[0]), (-1.0, -2.0));
    assert_eq!(
        marks(&mut b),
        (vec![3, HOST], vec![true, false], vec![true, false])
    );
    b.cov_mut(1)[0] = 9.0;
    assert_eq!(b.cov(1)[0], 9.0);
}

#[test]
fn cov_mut_and_whole_batch_writes_take_every_slot_to_the_host() {
    let mut b = batch(3);
    place(&mut b, 0, 1, false, false);
    b.cov_mut(0)[9] = 4.0;
    assert_eq!(marks(&mut b).0, vec![HOST; 3]);
    type Write = fn(&mut TrackBatch);
    let writes: [Write; 4] = [
        |b| b.state_mut().0[0][0] += 0.0,
        |b| b.predict_all(),
        |b| b.predict_slots(&[1]),
        |b| b.update_many(&[(1, 0)], &[[1.0, 2.0, 30.0, 60.0]], &[]),
    ];
    for write in writes {
        place(&mut b, 0, 1, false, false);
        place(&mut b, 2, 2, false, false);
        write(&mut b);
        assert_eq!(marks(&mut b).0, vec![HOST; 3]);
    }
    // One-slot calls take only their own slot back.
    for i in 0..3 {
        place(&mut b, i, 1, false, false);
    }
    b.predict(2);
    b.update(0, [1.0, 2.0, 30.0, 60.0], 0.5);
    assert_eq!(marks(&mut b).0, vec![HOST, 1, HOST]);
}

#[test]
fn single_slot_calls_out_of_range_change_nothing() {
    let mut b = batch(2);
    let before = (b.means.clone(), b.covs.clone());
    b.predict(2);
    b.update(2, [1.0, 2.0, 3.0, 4.0], 0.9);
    b.update(7, [1.0, 2.0, 3.0, 4.0], 0.9);
    b.predict_slots(&[2, 99]);
    // A slot or detection one past the end is out of range too.
    b.update_many(
        &[(5, 0), (2, 0), (0, 3), (0, 1)],
        &[[1.0, 2.0, 3.0, 4.0]],
        &[0.9],
    );
    assert_eq!((b.means.clone(), b.covs.clone()), before);
    assert_eq!(b.tlwh(2), [0.0; 4]);
    assert_eq!(b.tlwh(0), [0.0, 0.0, 20.0, 40.0]);
}

#[test]
fn clone_is_a_host_copy_with_a_new_identity() {
    let mut b = batch(2);
    place(&mut b, 1, 6, false, true);
    let mut c = b.clone();
    assert!(!Arc::ptr_eq(&b.res.token, &c.res.token));
    assert_eq!((c.means(), c.covs()), (b.means(), b.covs()));
    assert_eq!(c.model(), b.model());
    assert_eq!(
        marks(&mut c),
        (vec![HOST; 2], vec![false; 2], vec![false; 2])
    );
}

#[test]
fn reset_non_finite_reinitiates_only_broken_matched_slots() {
    let mut b = batch(3);
    let dets = [[50.0, 60.0, 10.0, 30.0], [1.0, 1.0, 1.0, 1.0]];
    b.mean_mut(0)[4] = f32::NAN;
    b.mean_mut(1)[2] = f32::INFINITY;
    b.mean_mut(2)[0] = f32::NAN;
    let kept = (*b.mean(2), *b.cov(2));
    place(&mut b, 0, 8, false, false);
    // Slot 2 is broken but its detection is missing; slot 9 does not exist.
    let n = b.reset_non_finite(&[(0, 0), (1, 1), (2, 5), (9, 0)], &dets);
    assert_eq!(n, 2);
    let mut fresh = TrackBatch::new(*b.model());
    fresh.push(dets[0]);
    fresh.push(dets[1]);
    assert_eq!((b.mean(0), b.cov(0)), (fresh.mean(0), fresh.cov(0)));
    assert_eq!((b.mean(1), b.cov(1)), (fresh.mean(1), fresh.cov(1)));
    assert_eq!(b.mean(2)[1..], kept.0[1..]);
    assert_eq!(*b.cov(2), kept.1);
    assert_eq!(marks(&mut b).0[0], HOST);
    // A finite slot is left alone even when matched.
    let mut ok = batch(1);
    let before = *ok.mean(0);
    assert_eq!(ok.reset_non_finite(&[(0, 0)], &dets), 0);
    assert_eq!(*ok.mean(0), before);
}

#[cfg(debug_assertions)]
#[test]
#[should_panic(expected = "covariance is on the device")]
fn reading_a_device_covariance_on_the_host_is_caught() {
    let mut b = batch(1);
    place(&mut b, 0, 0, true, false);
    let _ = b.cov(0);
}

#[cfg(debug_assertions)]
#[test]
#[should_panic(expected = "fetch them first")]
fn a_whole_batch_write_over_device_covariances_is_caught() {
    let mut b = batch(2);
    place(&mut b, 1, 0, true, false);
    b.predict_all();
}

#[test]
fn predict_slots_and_update_many_touch_only_their_slots() {
    let mut a = batch(5);
    for i in 0..5 {
        a.mean_mut(i)[4] = 1.0 + i as f32;
    }
    let mut b = a.clone();
    a.predict_slots(&[1, 3]);
    b.predict(1);
    b.predict(3);
    assert_eq!((a.means(), a.covs()), (b.means(), b.covs()));
    assert_ne!(a.mean(1)[0], batch(5).mean(1)[0], "slot 1 moved");
    let dets = [[5.0, 6.0, 30.0, 50.0], [40.0, 20.0, 25.0, 45.0]];
    a.update_many(&[(4, 0), (2, 1)], &dets, &[0.9, 0.4]);
    b.update(4, dets[0], 0.9);
    b.update(2, dets[1], 0.4);
    assert_eq!((a.means(), a.covs()), (b.means(), b.covs()));
}
