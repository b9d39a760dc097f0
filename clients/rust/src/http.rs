//! The HTTP calls a client needs, spoken directly over TCP (HTTP/1.1, `Connection: close`): the
//! server is ours and answers with a `Content-Length` or by closing, so a full HTTP client would
//! add weight and nothing else.

use serde::Deserialize;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::{ClientError, ServerUrl};

/// A room the server created.
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
pub struct CreatedRoom {
    /// Its name.
    pub room: String,
    /// Its join token.
    pub token: String,
    /// Its view token, if private.
    #[serde(default)]
    pub view_token: Option<String>,
}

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
    let server = ServerUrl::parse(url)?;
    let full = server.http(path);
    let err = |error: String| ClientError::Http { url: full.clone(), error };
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
    let body = serde_json::json!({"room": room, "private": private}).to_string();
    let (status, answer) = request(url, "POST", "/api/rooms", &body).await?;
    if status != 201 {
        return Err(ClientError::Http { url: url.to_owned(), error: format!("creating a room: {status}: {answer}") });
    }
    serde_json::from_str(&answer)
        .map_err(|e| ClientError::Http { url: url.to_owned(), error: format!("creating a room: {e}") })
}

/// `POST /api/rooms/{room}/replay`: asks the server to replay the recording `file` (a name in its
/// record folder) into `room` as participant `name` (the server picks one if `None`), once or
/// looping. `token` is the room's join token or the admin token. Returns the server's answer
/// (JSON with `room`, `name`, `stream`, `frames`, `fps`, `loop`).
pub async fn start_replay(
    url: &str,
    room: &str,
    token: &str,
    file: &str,
    name: Option<&str>,
    looping: bool,
) -> Result<serde_json::Value, ClientError> {
    let body = serde_json::json!({"file": file, "name": name, "loop": looping}).to_string();
    let path = format!("/api/rooms/{room}/replay");
    let (status, answer) = request_with_token(url, "POST", &path, &body, Some(token)).await?;
    let refused = |error: String| ClientError::Http { url: url.to_owned(), error };
    if status != 202 {
        return Err(refused(format!("replaying {file} into room {room}: {status}: {answer}")));
    }
    serde_json::from_str(&answer).map_err(|e| refused(format!("replaying {file}: {e}")))
}
