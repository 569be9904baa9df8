//! The study designs (`gaitsweep::design`) and the sensitivity indices
//! (`gaitsweep::sensitivity`) on their own: against SALib 1.6.0's and
//! scipy's numbers (the fixtures in tests/fixtures/salib/, written by
//! tests/python/make_salib_fixtures.py from the pinned SALib; the test
//! `salib_live` runs that script again and SALib itself on a real design
//! sweep), known indices recovered, the errors a user reads, the seeded
//! draws pinned, and properties over many seeds.

mod designs {
    pub mod analytic;
    pub mod errors;
    pub mod fixtures;
    pub mod golden;
    pub mod properties;
    pub mod salib_designs;
    pub mod salib_indices;
}
