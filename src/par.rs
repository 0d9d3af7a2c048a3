//! Parallel iteration in one place.
//!
//! The crate's loops over runs are written with rayon's method names
//! (`items.par_iter().map(f).collect()`, `range.into_par_iter()`, `.enumerate()`,
//! `.fold(identity, op).reduce(identity, op)`) and import them with
//! `use crate::par::prelude::*`:
//!
//! - with the `parallel` feature these are rayon's own iterators, run on the current rayon
//!   pool ([`install`] chooses its size);
//! - without it they are plain sequential iterators over the same items.
//!
//! Either way the output is in input order (rayon's indexed `collect` keeps it), so every
//! result is bit-identical with and without the feature. A `fold` + `reduce` gives the
//! same result as long as its `reduce` is associative and its identity neutral, which
//! rayon already requires since it splits the work differently from run to run.

#[cfg(feature = "parallel")]
pub(crate) mod prelude {
    //! rayon's parallel iterator traits.
    pub(crate) use rayon::prelude::*;
}

#[cfg(not(feature = "parallel"))]
pub(crate) mod prelude {
    //! The sequential stand-ins of rayon's `par_iter` and `into_par_iter`.
    pub(crate) use super::sequential::*;
}

/// The number of threads the runs are spread over: the current rayon pool's size, or 1
/// without the `parallel` feature.
#[cfg(feature = "parallel")]
#[cfg_attr(
    not(all(feature = "files", feature = "plots")),
    allow(
        dead_code,
        reason = "used by the experiments (features `files` and `plots`)"
    )
)]
pub(crate) fn current_num_threads() -> usize {
    rayon::current_num_threads()
}

/// The number of threads the runs are spread over: the current rayon pool's size, or 1
/// without the `parallel` feature.
#[cfg(not(feature = "parallel"))]
#[cfg_attr(
    not(all(feature = "files", feature = "plots")),
    allow(
        dead_code,
        reason = "used by the experiments (features `files` and `plots`)"
    )
)]
pub(crate) fn current_num_threads() -> usize {
    1
}

/// Runs `f` on a new pool of `threads` threads (`Err`: why the pool could not be built).
/// Without the `parallel` feature `f` runs on the calling thread, whatever `threads` is.
#[cfg(feature = "parallel")]
#[cfg_attr(
    not(all(feature = "files", feature = "plots")),
    allow(
        dead_code,
        reason = "used by the experiments (features `files` and `plots`)"
    )
)]
pub(crate) fn install<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> Result<R, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(|pool| pool.install(f))
        .map_err(|e| e.to_string())
}

/// Runs `f` on a new pool of `threads` threads (`Err`: why the pool could not be built).
/// Without the `parallel` feature `f` runs on the calling thread, whatever `threads` is.
#[cfg(not(feature = "parallel"))]
#[cfg_attr(
    not(all(feature = "files", feature = "plots")),
    allow(
        dead_code,
        reason = "used by the experiments (features `files` and `plots`)"
    )
)]
pub(crate) fn install<R: Send>(_threads: usize, f: impl FnOnce() -> R + Send) -> Result<R, String> {
    Ok(f())
}

#[cfg(not(feature = "parallel"))]
#[allow(
    dead_code,
    reason = "mirrors the rayon methods the crate uses; some only in feature-gated modules"
)]
mod sequential {
    /// A sequential iterator with the rayon method names the crate uses.
    pub(crate) struct Iter<I>(I);

    /// `par_iter()` on a slice (or anything that derefs to one): its items in order.
    pub(crate) trait IntoParallelRefIterator<'a> {
        /// The items' type.
        type Item: 'a;
        /// The items, in order.
        fn par_iter(&'a self) -> Iter<std::slice::Iter<'a, Self::Item>>;
    }

    impl<'a, T: 'a> IntoParallelRefIterator<'a> for [T] {
        type Item = T;
        fn par_iter(&'a self) -> Iter<std::slice::Iter<'a, T>> {
            Iter(self.iter())
        }
    }

    /// `into_par_iter()` on anything iterable (a `Vec`, a range): its items in order.
    pub(crate) trait IntoParallelIterator: IntoIterator + Sized {
        /// The items, in order.
        fn into_par_iter(self) -> Iter<Self::IntoIter> {
            Iter(self.into_iter())
        }
    }

    impl<T: IntoIterator> IntoParallelIterator for T {}

    impl<I: Iterator> Iter<I> {
        /// `f` of every item, in order.
        pub(crate) fn map<U, F: FnMut(I::Item) -> U>(self, f: F) -> Iter<std::iter::Map<I, F>> {
            Iter(self.0.map(f))
        }

        /// Every item with its index.
        pub(crate) fn enumerate(self) -> Iter<std::iter::Enumerate<I>> {
            Iter(self.0.enumerate())
        }

        /// One accumulator over every item (rayon: one per split).
        pub(crate) fn fold<T, Id: Fn() -> T, F: FnMut(T, I::Item) -> T>(
            self,
            identity: Id,
            op: F,
        ) -> Iter<std::iter::Once<T>> {
            Iter(std::iter::once(self.0.fold(identity(), op)))
        }

        /// Every item combined with `op`, starting from `identity()`.
        pub(crate) fn reduce<Id: Fn() -> I::Item, F: FnMut(I::Item, I::Item) -> I::Item>(
            self,
            identity: Id,
            op: F,
        ) -> I::Item {
            self.0.fold(identity(), op)
        }

        /// The items collected in order (a `Result` stops at the first error).
        pub(crate) fn collect<C: FromIterator<I::Item>>(self) -> C {
            self.0.collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::prelude::*;

    #[test]
    fn map_keeps_the_input_order() {
        let items: Vec<u64> = (0..10_000).collect();
        let squares: Vec<u64> = items.par_iter().map(|x| x * x).collect();
        assert!(squares
            .iter()
            .enumerate()
            .all(|(k, &s)| s == (k * k) as u64));
        let indexed: Vec<(usize, u64)> =
            items.par_iter().enumerate().map(|(k, &x)| (k, x)).collect();
        assert!(indexed.iter().all(|&(k, x)| k as u64 == x));
        let owned: Vec<u64> = (0..10_000u64).into_par_iter().map(|x| x + 1).collect();
        assert_eq!(owned.first(), Some(&1));
        assert_eq!(owned.last(), Some(&10_000));
    }

    #[test]
    fn collecting_results_fails_on_an_error() {
        let items: Vec<i32> = (0..100).collect();
        let r: Result<Vec<i32>, i32> = items
            .par_iter()
            .map(|&x| if x == 57 { Err(x) } else { Ok(x) })
            .collect();
        assert_eq!(r, Err(57));
    }

    #[test]
    fn fold_then_reduce_sums_every_item_once() {
        let total = (0..1000u64)
            .into_par_iter()
            .fold(|| 0u64, |a, x| a + x)
            .reduce(|| 0, |a, b| a + b);
        assert_eq!(total, 999 * 1000 / 2);
    }
}
