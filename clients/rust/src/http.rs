//! The HTTP calls a client needs, spoken directly over TCP (HTTP/1.1, `Connection: close`): the
//! server is ours and answers with a `Content-Length` or by closing, so a full HTTP client would
//! add weight and nothing else. Every request is bounded by [`TIMEOUT`], connecting to the last
//! byte of the answer.

use std::time::Duration;

pub use facecast_protocol::CreatedRoom;
use facecast_protocol::{ReplayRequest, ReplayStarted, RoomRequest};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::{ClientError, ServerUrl};

/// The longest a request may take, from connecting to the end of the answer: a server that
/// accepts and never answers (or never closes) fails the call instead of hanging it.
pub const TIMEOUT: Duration = Duration::from_secs(30);

/// Sends one request; returns the status code and the body.
pub async fn request(url: &str, method: &str, path: &str, body: &str) -> Result<(u16, String), ClientError> {
    request_with_token(url, method, path, body, None).await
}

/// Sends one request with `Authorization: Bearer <token>` if `token` is given.
pub async fn request_with_token(
    url: &str,
    method: &str,
    path: &str,
    body: &str,
    token: Option<&str>,
) -> Result<(u16, String), ClientError> {
    request_within(url, method, path, body, token, TIMEOUT).await
}

async fn request_within(
    url: &str,
    method: &str,
    path: &str,
    body: &str,
    token: Option<&str>,
    limit: Duration,
) -> Result<(u16, String), ClientError> {
    let server = ServerUrl::parse(url)?;
    let full = server.http(path);
    let err = |error: String| ClientError::Http { url: full.clone(), error };
    let exchange = async {
        let mut stream = TcpStream::connect(&server.authority).await.map_err(|e| err(e.to_string()))?;
        let request = format!(
            "{method} {path} HTTP/1.1\r\nhost: {}\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n{}\r\n{body}",
            server.authority,
            body.len(),
            token.map(|t| format!("authorization: Bearer {t}\r\n")).unwrap_or_default()
        );
        stream.write_all(request.as_bytes()).await.map_err(|e| err(e.to_string()))?;
        let mut response = Vec::new();
        stream.read_to_end(&mut response).await.map_err(|e| err(e.to_string()))?;
        Ok(response)
    };
    let response = match tokio::time::timeout(limit, exchange).await {
        Ok(response) => response?,
        Err(_) => return Err(err(format!("no whole answer within {} s", limit.as_secs_f64()))),
    };
    let text = String::from_utf8_lossy(&response);
    let (head, body) =
        text.split_once("\r\n\r\n").ok_or_else(|| err("expected an HTTP response, found no header end".into()))?;
    let status =
        head.split(' ').nth(1).and_then(|s| s.parse().ok()).ok_or_else(|| {
            err(format!("expected an HTTP status line, found '{}'", head.lines().next().unwrap_or("")))
        })?;
    Ok((status, body.to_owned()))
}

/// `POST /api/rooms`: a new room (named, or with a name the server picks).
pub async fn create_room(url: &str, room: Option<&str>, private: bool) -> Result<CreatedRoom, ClientError> {
    let wanted = RoomRequest { room: room.map(str::to_owned), private };
    let body = serde_json::to_string(&wanted).unwrap_or_default();
    let (status, answer) = request(url, "POST", "/api/rooms", &body).await?;
    if status != 201 {
        return Err(ClientError::Http { url: url.to_owned(), error: format!("creating a room: {status}: {answer}") });
    }
    serde_json::from_str(&answer)
        .map_err(|e| ClientError::Http { url: url.to_owned(), error: format!("creating a room: {e}") })
}

/// `POST /api/rooms/{room}/replay`: asks the server to replay the recording `file` (a name in its
/// record folder) into `room` as participant `name` (the server picks one if `None`), once or
/// looping. `token` is the room's join token or the admin token. Returns the server's answer.
pub async fn start_replay(
    url: &str,
    room: &str,
    token: &str,
    file: &str,
    name: Option<&str>,
    looping: bool,
) -> Result<ReplayStarted, ClientError> {
    let request = ReplayRequest { file: file.to_owned(), name: name.map(str::to_owned), looping };
    let body = serde_json::to_string(&request)
        .map_err(|e| ClientError::Http { url: url.to_owned(), error: format!("replaying {file}: {e}") })?;
    let path = format!("/api/rooms/{room}/replay");
    let (status, answer) = request_with_token(url, "POST", &path, &body, Some(token)).await?;
    let refused = |error: String| ClientError::Http { url: url.to_owned(), error };
    if status != 202 {
        return Err(refused(format!("replaying {file} into room {room}: {status}: {answer}")));
    }
    serde_json::from_str(&answer).map_err(|e| refused(format!("replaying {file}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_server_that_never_answers_fails_the_request_in_time() {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let url = format!("http://{}", listener.local_addr().unwrap());
        // Accepts, reads nothing, answers nothing, keeps the connection open.
        let silent = tokio::spawn(async move {
            let (socket, _) = listener.accept().await.unwrap();
            tokio::time::sleep(Duration::from_secs(5)).await;
            drop(socket);
        });
        let limit = Duration::from_millis(200);
        let started = std::time::Instant::now();
        let e = request_within(&url, "GET", "/healthz", "", None, limit).await.unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(2), "{:?}", started.elapsed());
        assert!(e.to_string().ends_with("no whole answer within 0.2 s"), "{e}");
        silent.abort();
    }
}
