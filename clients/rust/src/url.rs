//! Server URLs: `http://host:port`, `ws://host:port` or plain `host:port`.

use crate::ClientError;

/// A server's address, as given on the command line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServerUrl {
    /// `host:port`.
    pub authority: String,
}

impl ServerUrl {
    /// Parses `http://host:port[/]`, `ws://host:port[/]` or `host:port`. TLS (`https`, `wss`) is a
    /// proxy's job in front of the server and not spoken by this client.
    pub fn parse(url: &str) -> Result<ServerUrl, ClientError> {
        let bad = |expected| ClientError::Url { url: url.to_owned(), expected };
        let rest = match url.split_once("://") {
            Some(("http" | "ws", rest)) => rest,
            Some(_) => return Err(bad("http://HOST:PORT or ws://HOST:PORT (no TLS in this client)")),
            None => url,
        };
        let authority = rest.trim_end_matches('/');
        if authority.is_empty() || authority.contains('/') || authority.contains('?') {
            return Err(bad("http://HOST:PORT with no path"));
        }
        let authority = if authority.rsplit_once(':').is_some_and(|(_, p)| p.parse::<u16>().is_ok()) {
            authority.to_owned()
        } else {
            format!("{authority}:80")
        };
        Ok(ServerUrl { authority })
    }

    /// The WebSocket URL of a room's endpoint (`participant` or `view`).
    pub fn socket(&self, room: &str, endpoint: &str) -> String {
        format!("ws://{}/ws/{room}/{endpoint}", self.authority)
    }

    /// An HTTP URL on the server.
    pub fn http(&self, path: &str) -> String {
        format!("http://{}{path}", self.authority)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forms() {
        assert_eq!(ServerUrl::parse("http://127.0.0.1:8080/").unwrap().authority, "127.0.0.1:8080");
        assert_eq!(ServerUrl::parse("ws://h:1").unwrap().socket("demo", "view"), "ws://h:1/ws/demo/view");
        assert_eq!(ServerUrl::parse("localhost").unwrap().authority, "localhost:80");
        assert!(ServerUrl::parse("https://x").is_err());
        assert!(ServerUrl::parse("http://x/y").is_err());
    }
}
