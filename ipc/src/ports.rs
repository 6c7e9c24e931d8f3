//! Opening the ports of each channel.

use core::fmt::Debug;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use shm_types::{Channel, ServiceNameError};

use crate::qos;

/// A publisher of `T` on the `ipc` service variant.
pub type Publisher<T> = iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>;
/// A subscriber of `T` on the `ipc` service variant.
pub type Subscriber<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;
/// An event notifier.
pub type Notifier = iceoryx2::port::notifier::Notifier<ipc::Service>;
/// An event listener.
pub type Listener = iceoryx2::port::listener::Listener<ipc::Service>;

/// Why a node or a port could not be set up. Names the service and the step that failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The configured service prefix is not usable.
    #[error("service prefix `{prefix}`: {source}")]
    Prefix {
        /// The prefix.
        prefix: String,
        /// What is wrong with it.
        source: ServiceNameError,
    },
    /// iceoryx2 refused an operation.
    #[error("iceoryx2: {what} `{service}`: {reason}")]
    Iceoryx {
        /// What was attempted ("create node", "open publish-subscribe service", ...).
        what: &'static str,
        /// The service (or node) name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
}

fn refused(what: &'static str, service: &str, reason: impl Debug) -> IpcError {
    IpcError::Iceoryx {
        what,
        service: service.to_string(),
        reason: format!("{reason:?}"),
    }
}

/// One process's iceoryx2 node and the prefix of its services.
pub struct Ipc {
    node: Node<ipc::Service>,
    prefix: String,
}

impl Ipc {
    /// Creates the node `node_name` for services under `prefix`. Signal handling is left to the
    /// process ([`crate::signals`]), so a real-time loop never sleeps inside iceoryx2.
    pub fn new(node_name: &str, prefix: &str) -> Result<Self, IpcError> {
        shm_types::validate_prefix(prefix).map_err(|source| IpcError::Prefix {
            prefix: prefix.to_string(),
            source,
        })?;
        // iceoryx2 warnings print whole port structures; errors are what an operator needs.
        // IOX2_LOG_LEVEL (trace, debug, info, warn, error, fatal) overrides this.
        set_log_level_from_env_or(LogLevel::Error);
        let name = NodeName::new(node_name).map_err(|e| refused("name node", node_name, e))?;
        // An explicit default config: the same values iceoryx2 falls back to, without the
        // warning it prints when it finds no config file.
        let node = NodeBuilder::new()
            .config(&Config::default())
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| refused("create node", node_name, e))?;
        Ok(Self {
            node,
            prefix: prefix.to_string(),
        })
    }

    /// The node.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The service prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The full service name of `channel`.
    pub fn service_name(&self, channel: Channel) -> ServiceName {
        let name = shm_types::service_name(&self.prefix, channel)
            .expect("the prefix was validated when the node was created");
        ServiceName::new(name.as_str()).expect("prefix and suffix form a valid service name")
    }

    fn pub_sub<T>(
        &self,
        channel: Channel,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        IpcError,
    >
    where
        T: Debug + ZeroCopySend + 'static,
    {
        let settings = qos::pub_sub(channel);
        let name = self.service_name(channel);
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .subscriber_max_buffer_size(settings.subscriber_buffer)
            .history_size(settings.history)
            .max_publishers(settings.max_publishers)
            .max_subscribers(settings.max_subscribers)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| refused("open publish-subscribe service", name.as_str(), e))
    }

    /// A publisher on `channel`, with its connections established.
    pub fn publisher<T>(&self, channel: Channel) -> Result<Publisher<T>, IpcError>
    where
        T: Debug + ZeroCopySend + 'static,
    {
        let name = self.service_name(channel);
        let publisher = self
            .pub_sub::<T>(channel)?
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| refused("create publisher", name.as_str(), e))?;
        publisher
            .update_connections()
            .map_err(|e| refused("connect publisher", name.as_str(), e))?;
        Ok(publisher)
    }

    /// A subscriber on `channel`.
    pub fn subscriber<T>(&self, channel: Channel) -> Result<Subscriber<T>, IpcError>
    where
        T: Debug + ZeroCopySend + 'static,
    {
        let name = self.service_name(channel);
        let settings = qos::pub_sub(channel);
        self.pub_sub::<T>(channel)?
            .subscriber_builder()
            .buffer_size(settings.subscriber_buffer)
            .create()
            .map_err(|e| refused("create subscriber", name.as_str(), e))
    }

    fn event(
        &self,
        channel: Channel,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, IpcError> {
        let name = self.service_name(channel);
        self.node
            .service_builder(&name)
            .event()
            .open_or_create()
            .map_err(|e| refused("open event service", name.as_str(), e))
    }

    /// A notifier on the event `channel`.
    pub fn notifier(&self, channel: Channel) -> Result<Notifier, IpcError> {
        let name = self.service_name(channel);
        self.event(channel)?
            .notifier_builder()
            .create()
            .map_err(|e| refused("create notifier", name.as_str(), e))
    }

    /// A listener on the event `channel`.
    pub fn listener(&self, channel: Channel) -> Result<Listener, IpcError> {
        let name = self.service_name(channel);
        self.event(channel)?
            .listener_builder()
            .create()
            .map_err(|e| refused("create listener", name.as_str(), e))
    }
}
