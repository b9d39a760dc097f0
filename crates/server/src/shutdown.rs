//! Graceful shutdown: one signal that every task can wait for, and a count of the tasks still
//! running so that the server can wait for the last socket to say goodbye.

use std::sync::Arc;

use tokio::sync::{mpsc, watch};

/// Tells tasks that the server is stopping. Cloned into every task that must react.
#[derive(Clone, Debug)]
pub struct Shutdown {
    signal: watch::Receiver<bool>,
    // Held, never used: the server knows all tasks are gone when every clone is dropped.
    _alive: mpsc::Sender<()>,
}

impl Shutdown {
    /// Waits until shutdown begins (at once if it has).
    pub async fn recv(&mut self) {
        // An error means the trigger is gone, which only happens when the server itself is gone.
        let _ = self.signal.wait_for(|stop| *stop).await;
    }
}

/// The owner's side: starts shutdown and waits for every [`Shutdown`] to be dropped.
#[derive(Debug)]
pub struct ShutdownTrigger {
    signal: Arc<watch::Sender<bool>>,
    alive_tx: Option<mpsc::Sender<()>>,
    alive_rx: mpsc::Receiver<()>,
}

impl Default for ShutdownTrigger {
    fn default() -> Self {
        Self::new()
    }
}

impl ShutdownTrigger {
    /// A trigger that has not fired.
    pub fn new() -> Self {
        let (signal, _) = watch::channel(false);
        let signal = Arc::new(signal);
        let (alive_tx, alive_rx) = mpsc::channel(1);
        ShutdownTrigger { signal, alive_tx: Some(alive_tx), alive_rx }
    }

    /// A new listener; it counts as running until dropped.
    pub fn subscribe(&self) -> Shutdown {
        let alive = self.alive_tx.clone().expect("subscribe is only called before wait_for_tasks");
        Shutdown { signal: self.signal.subscribe(), _alive: alive }
    }

    /// A handle that can start shutdown from another task.
    pub fn firer(&self) -> ShutdownFirer {
        ShutdownFirer(self.signal.clone())
    }

    /// Waits until every [`Shutdown`] handed out is dropped.
    pub async fn wait_for_tasks(mut self) {
        self.alive_tx = None;
        // `recv` returns `None` once every sender is gone; nothing is ever sent.
        let _ = self.alive_rx.recv().await;
    }
}

/// Starts shutdown; see [`ShutdownTrigger::firer`].
#[derive(Clone, Debug)]
pub struct ShutdownFirer(Arc<watch::Sender<bool>>);

impl ShutdownFirer {
    /// Starts shutdown.
    pub fn fire(&self) {
        self.0.send_replace(true);
    }
}
