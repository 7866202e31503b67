//! timely's network threads of a cluster run: started on the sockets of the handshake,
//! joined at the end, and a peer lost on the way turned into one error naming it.

use super::peer_loss::Watch;
use super::{Cluster, RunError};
use std::net::TcpStream;
use std::panic::{AssertUnwindSafe, catch_unwind};
use timely::communication::Hooks;
use timely::communication::allocator::zero_copy::initialize::{
    CommsGuard, initialize_networking_from_sockets,
};
use timely::communication::allocator::{AllocatorBuilder, ProcessBuilder};

/// The running network threads of this process.
pub struct Network {
    threads: CommsGuard,
    watch: Watch,
    hosts: Vec<String>,
}

/// Starts timely's send and receive threads on `sockets` (one per process, `None` for this
/// one) and returns the workers' allocators.
pub fn hand_over(
    sockets: Vec<Option<TcpStream>>,
    cluster: &Cluster,
    workers: usize,
) -> Result<(Vec<AllocatorBuilder>, Network), RunError> {
    // Watching before the threads start: a peer can go at once.
    let watch = Watch::start();
    let hooks = Hooks::default();
    let local =
        ProcessBuilder::new_typed_vector(workers, hooks.refill.clone(), hooks.spill.clone());
    let (builders, threads) =
        initialize_networking_from_sockets(local, sockets, cluster.process, workers, hooks)
            .map_err(|e| RunError::Failed(format!("cannot start the network threads: {e}")))?;
    let network = Network {
        threads,
        watch,
        hosts: cluster.hosts.clone(),
    };
    Ok((
        builders.into_iter().map(AllocatorBuilder::Tcp).collect(),
        network,
    ))
}

impl Network {
    /// Joins the network threads once the workers are done; `Err` names a lost peer.
    pub fn shut_down(self) -> Result<(), RunError> {
        let Network {
            threads,
            watch,
            hosts,
        } = self;
        if watch.lost().is_none() {
            // Joining panics when a thread panicked: a peer lost during the shutdown.
            let _ = catch_unwind(AssertUnwindSafe(|| drop(threads)));
        } else {
            // The threads ended in the cascade of panics; joining them would panic again.
            std::mem::forget(threads);
        }
        match watch.lost() {
            None => Ok(()),
            Some(lost) => Err(RunError::Failed(format!(
                "lost process {}{}: {}",
                lost.process,
                hosts
                    .get(lost.process)
                    .map_or(String::new(), |h| format!(" ({h})")),
                lost.cause
            ))),
        }
    }
}
