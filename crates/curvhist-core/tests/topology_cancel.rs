//! Ctrl-C during the topology build: its own test binary, since the cancel flag is one per
//! process and would stop the other tests' builds.

mod common;

use common::analytic::{sphere, Tessellation};
use curvhist_core::topology::Topology;

#[test]
fn a_requested_stop_ends_the_build_and_a_plain_build_ignores_it() {
    let mesh = sphere(1.0, 40, Tessellation::Irregular { seed: 7 }).mesh;
    curvhist_core::cancel::request();
    let cancelled = Topology::try_build(&mesh);
    let plain = Topology::build(&mesh); // tests and tools: never cancelled
    assert!(curvhist_core::cancel::reset(), "the build saw the request");
    assert!(matches!(cancelled, Err(curvhist_core::Error::Cancelled)));
    assert_eq!(plain.vertex_neighbors, Topology::try_build(&mesh).unwrap().vertex_neighbors);
}
