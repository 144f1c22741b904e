//! Lazy PRM checks an edge only when its search reaches a node through it, yet returns the path
//! eager PRM (every edge checked when joined) returns: the shortest in the roadmap of valid
//! edges. On the partition corridor, whose walls block many edges, for several seeds: the same
//! path, with far fewer validity checks.
mod common;

#[test]
fn lazy_prm_finds_the_eager_path_with_fewer_checks() {
    let (lazy_checks, eager_checks) =
        common::lazy_and_eager_prm_agree(&common::partition_corridor(), 0..8);
    assert!(
        2 * lazy_checks < eager_checks,
        "lazy {lazy_checks} vs eager {eager_checks} checks"
    );
}
