//! Checks of a packed file's content split into contiguous chunks and run
//! on several threads (`std::thread::scope`, no pool), reporting exactly
//! what one pass over the chunks in order reports: the failure of the
//! lowest-numbered failing chunk.
//!
//! One thread runs every chunk on the calling thread, in order, and stops
//! at the first failure: no thread is spawned.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// Run `check(i, state)` for the chunks `i` in `0..n` on up to `threads`
/// threads (the calling thread is one of them) and return the error of the
/// lowest-numbered chunk that fails, or `Ok` if none does.
///
/// `check` must report the first failure inside its chunk in the order a
/// single pass would meet it; then the result is that pass's whatever the
/// thread count. `state` is per thread, made by `init` (scratch buffers, a
/// count of bytes read): with one thread there is one, carried through
/// every chunk in order.
///
/// Chunks are handed out in increasing order from a shared counter, so
/// threads read neighbouring parts of the data at any time. A thread takes
/// no chunk past the lowest failing one found so far; every chunk below it
/// has been handed out and runs to its end, which is what makes the lowest
/// failure the one reported. A thread that cannot be started leaves its
/// share to the others (at worst the calling thread does it all). A panic
/// in `check` is resumed on the calling thread.
pub(crate) fn first_failure<S, E, I, C>(
    threads: usize,
    n: usize,
    init: I,
    check: C,
) -> Result<(), E>
where
    E: Send,
    I: Fn() -> S + Sync,
    C: Fn(usize, &mut S) -> Result<(), E> + Sync,
{
    let threads = threads.min(n);
    if threads <= 1 {
        let mut state = init();
        return (0..n).try_for_each(|i| check(i, &mut state));
    }
    let next = AtomicUsize::new(0);
    // lowest failing chunk so far (usize::MAX: none)
    let stop = AtomicUsize::new(usize::MAX);
    let failed: Mutex<Option<(usize, E)>> = Mutex::new(None);
    let work = || {
        let mut state = init();
        loop {
            let i = next.fetch_add(1, Relaxed);
            if i >= n || i > stop.load(Relaxed) {
                return;
            }
            if let Err(e) = check(i, &mut state) {
                stop.fetch_min(i, Relaxed);
                let mut f = failed.lock().unwrap_or_else(|p| p.into_inner());
                if f.as_ref().is_none_or(|(j, _)| i < *j) {
                    *f = Some((i, e));
                }
            }
        }
    };
    std::thread::scope(|scope| {
        let helpers: Vec<_> = (1..threads)
            .map_while(|_| {
                std::thread::Builder::new()
                    .name("fragtex-validate".into())
                    .spawn_scoped(scope, work)
                    .ok()
            })
            .collect();
        work();
        for h in helpers {
            if let Err(p) = h.join() {
                std::panic::resume_unwind(p);
            }
        }
    });
    match failed.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some((_, e)) => Err(e),
        None => Ok(()),
    }
}

/// `f(i)` for the chunks `i` in `0..n` on up to `threads` threads (as
/// [`first_failure`] runs them), the results in chunk order.
pub(crate) fn map<T, F>(threads: usize, n: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync,
{
    if threads.min(n) <= 1 {
        return (0..n).map(f).collect();
    }
    let slots: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let all = first_failure(
        threads,
        n,
        || (),
        |i, _| {
            let v = f(i);
            *slots[i].lock().unwrap_or_else(|p| p.into_inner()) = Some(v);
            Ok::<(), ()>(())
        },
    );
    debug_assert!(all.is_ok());
    // nothing fails, so every chunk ran and every slot is filled
    slots
        .into_iter()
        .filter_map(|s| s.into_inner().unwrap_or_else(|p| p.into_inner()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The lowest failing chunk is reported whatever the threads and
    /// however late it fails: the early chunks are slow, the late ones
    /// fail at once.
    #[test]
    fn the_lowest_failure_wins() {
        let fails = |i: usize| i % 7 == 3 || i > 40;
        for threads in [1, 2, 3, 4, 8] {
            for first in [3, 10, 17] {
                let r = first_failure(
                    threads,
                    60,
                    || (),
                    |i, _| {
                        if i < 20 {
                            std::thread::sleep(Duration::from_millis(2));
                        }
                        if i >= first && fails(i) {
                            Err(i)
                        } else {
                            Ok(())
                        }
                    },
                );
                let want = (first..60).find(|&i| fails(i));
                assert_eq!(r.err(), want, "threads {threads} first {first}");
            }
            assert_eq!(
                first_failure(threads, 60, || (), |_, _| Ok::<(), ()>(())),
                Ok(())
            );
            assert_eq!(first_failure(threads, 0, || (), |_, _| Err(0)), Ok(()));
        }
    }

    /// Several threads really run (one per thread asked for, here), each
    /// with its own state; one thread is the caller's alone, in order.
    #[test]
    fn chunks_run_on_the_threads_asked_for() {
        let seen = Mutex::new(Vec::new());
        first_failure(
            4,
            64,
            || 0usize,
            |i, done: &mut usize| {
                *done += 1;
                std::thread::sleep(Duration::from_millis(3));
                seen.lock()
                    .unwrap()
                    .push((std::thread::current().id(), i, *done));
                Ok::<(), ()>(())
            },
        )
        .unwrap();
        let seen = seen.into_inner().unwrap();
        let mut chunks: Vec<usize> = seen.iter().map(|s| s.1).collect();
        chunks.sort_unstable();
        assert_eq!(chunks, (0..64).collect::<Vec<_>>());
        let mut ids: Vec<_> = seen.iter().map(|s| s.0).collect();
        ids.sort_unstable_by_key(|id| format!("{id:?}"));
        ids.dedup();
        assert!(ids.len() > 1, "one thread ran every chunk");
        assert!(ids.contains(&std::thread::current().id()));
        // a state per thread: its counts are 1, 2, 3, ... on each thread
        for id in &ids {
            let mut counts: Vec<usize> = seen.iter().filter(|s| s.0 == *id).map(|s| s.2).collect();
            counts.sort_unstable();
            assert_eq!(counts, (1..=counts.len()).collect::<Vec<_>>());
        }
        let order = Mutex::new(Vec::new());
        first_failure(
            1,
            10,
            || (),
            |i, _| {
                order.lock().unwrap().push((std::thread::current().id(), i));
                Ok::<(), ()>(())
            },
        )
        .unwrap();
        let order = order.into_inner().unwrap();
        assert!(order.iter().all(|o| o.0 == std::thread::current().id()));
        assert_eq!(
            order.iter().map(|o| o.1).collect::<Vec<_>>(),
            (0..10).collect::<Vec<_>>()
        );
    }

    #[test]
    fn map_keeps_chunk_order() {
        for threads in [1, 2, 5] {
            assert_eq!(
                map(threads, 100, |i| i * i),
                (0..100).map(|i| i * i).collect::<Vec<_>>()
            );
        }
    }
}
