//! The browser viewer (`clients/web/`), embedded in the binary so that a fresh clone serves it
//! with nothing else: the room list at `/`, a room's page at `/rooms/{room}`, the FAP studio at
//! `/studio`, and the static files under `/web/`. Pages are revalidated on every load (`no-cache`, with an `ETag`), so a
//! new binary's viewer is seen at once; the modules and the stylesheet too, since the page
//! imports them by fixed names.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::sync::OnceLock;

use axum::extract::Path;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

/// One embedded file: its path under `clients/web/`, content type and bytes.
#[derive(Debug)]
pub struct WebFile {
    /// The path under `clients/web/` (and under `/web/` in URLs).
    pub path: &'static str,
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its bytes.
    pub bytes: &'static [u8],
}

macro_rules! web_files {
    ($(($path:literal, $type:expr)),* $(,)?) => {
        &[$(WebFile {
            path: $path,
            content_type: $type,
            bytes: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../clients/web/", $path)),
        }),*]
    };
}

const HTML: &str = "text/html; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const WASM: &str = "application/wasm";
const BYTES: &str = "application/octet-stream";
const TEXT: &str = "text/plain; charset=utf-8";
const MARKDOWN: &str = "text/markdown; charset=utf-8";

/// Every file the viewer is made of (a test checks the list against the folder).
pub static FILES: &[WebFile] = web_files![
    ("index.html", HTML),
    ("room.html", HTML),
    ("studio.html", HTML),
    ("css/studio.css", "text/css; charset=utf-8"),
    ("css/viewer.css", "text/css; charset=utf-8"),
    ("js/arkit.js", JS),
    ("js/deform.js", JS),
    ("js/face.js", JS),
    ("js/fap-text.js", JS),
    ("js/model.js", JS),
    ("js/png16.js", JS),
    ("js/protocol.js", JS),
    ("js/reconnect.js", JS),
    ("js/render.js", JS),
    ("js/rooms.js", JS),
    ("js/stats.js", JS),
    ("js/studio.js", JS),
    ("js/viewer.js", JS),
    ("js/wire.js", JS),
    ("js/camera.js", JS),
    ("js/face-fap.js", JS),
    ("js/one-euro.js", JS),
    // The studio's face tracker: npm `@mediapipe/face_mesh`, as PROVENANCE.md there says.
    ("vendor/face_mesh/LICENSE", TEXT),
    ("vendor/face_mesh/PROVENANCE.md", MARKDOWN),
    ("vendor/face_mesh/face_mesh.binarypb", BYTES),
    ("vendor/face_mesh/face_mesh.js", JS),
    ("vendor/face_mesh/face_mesh_solution_packed_assets.data", BYTES),
    ("vendor/face_mesh/face_mesh_solution_packed_assets_loader.js", JS),
    ("vendor/face_mesh/face_mesh_solution_simd_wasm_bin.js", JS),
    ("vendor/face_mesh/face_mesh_solution_simd_wasm_bin.wasm", WASM),
];

/// The pages' Content-Security-Policy: scripts, styles and connections from this server only
/// (`connect-src 'self'` covers the page's own WebSocket), images also from `blob:` (the frame
/// mode's images), no framing.
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; script-src 'self'; style-src 'self'; \
     img-src 'self' blob: data:; connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// The studio's policy: the room pages' plus `'wasm-unsafe-eval'` and `'unsafe-eval'` for scripts,
/// because its camera runs MediaPipe's face tracker (`vendor/face_mesh/`, served from here): a
/// WebAssembly module, which a page may compile only with `'wasm-unsafe-eval'`, whose emscripten
/// bindings (embind) build their JavaScript wrappers with `new Function`, which needs
/// `'unsafe-eval'` (without it the tracker stops at its first binding: measured in Chromium).
/// Scripts still come from this server only. The other pages run no WebAssembly and keep the
/// stricter policy.
pub const STUDIO_CONTENT_SECURITY_POLICY: &str = "default-src 'none'; \
     script-src 'self' 'unsafe-eval' 'wasm-unsafe-eval'; style-src 'self'; img-src 'self' blob: data:; \
     connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// The embedded file at `path`, if any.
pub fn file(path: &str) -> Option<&'static WebFile> {
    FILES.iter().find(|f| f.path == path)
}

fn etag(f: &WebFile) -> &'static str {
    static TAGS: OnceLock<Vec<String>> = OnceLock::new();
    let tags = TAGS.get_or_init(|| {
        FILES
            .iter()
            .map(|f| {
                let mut h = DefaultHasher::new();
                f.bytes.hash(&mut h);
                format!("\"{:016x}\"", h.finish())
            })
            .collect()
    });
    let i = FILES.iter().position(|g| std::ptr::eq(g, f)).expect("a file of the table");
    &tags[i]
}

/// The answer for an embedded file: `304` if the client has this version, else the bytes.
fn serve(f: &'static WebFile, request: &HeaderMap) -> Response {
    let tag = etag(f);
    let mut headers = HeaderMap::new();
    headers.insert(header::ETAG, HeaderValue::from_static(tag));
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    headers.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    if f.content_type == HTML {
        let policy = if f.path == "studio.html" { STUDIO_CONTENT_SECURITY_POLICY } else { CONTENT_SECURITY_POLICY };
        headers.insert(header::CONTENT_SECURITY_POLICY, HeaderValue::from_static(policy));
        headers.insert(header::REFERRER_POLICY, HeaderValue::from_static("same-origin"));
    }
    let fresh = request
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.split(',').any(|t| t.trim() == tag));
    if fresh {
        return (StatusCode::NOT_MODIFIED, headers).into_response();
    }
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(f.content_type));
    (headers, f.bytes).into_response()
}

fn page(path: &str, request: &HeaderMap) -> Response {
    serve(file(path).expect("the pages are embedded"), request)
}

/// `GET /`: the room list.
pub async fn index(request: HeaderMap) -> Response {
    page("index.html", &request)
}

/// `GET /rooms/{room}`: a room's page (the page reads the room from its URL; an unknown room
/// shows the server's refusal there).
pub async fn room(Path(_room): Path<String>, request: HeaderMap) -> Response {
    page("room.html", &request)
}

/// `GET /studio`: the FAP studio (it reads the room, name and token from its form or its query).
pub async fn studio(request: HeaderMap) -> Response {
    page("studio.html", &request)
}

/// `GET /web/{*path}`: the viewer's files; `404` for anything else.
pub async fn asset(Path(path): Path<String>, request: HeaderMap) -> Response {
    match file(&path) {
        Some(f) => serve(f, &request),
        None => (
            StatusCode::NOT_FOUND,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            format!("no file /web/{path}\n"),
        )
            .into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file of `clients/web/` the page loads is in the table, and nothing else is.
    #[test]
    fn the_table_holds_every_file_of_the_viewer() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../clients/web");
        let mut found = Vec::new();
        for dir in ["", "css", "js", "vendor/face_mesh"] {
            for entry in std::fs::read_dir(root.join(dir)).unwrap() {
                let path = entry.unwrap().path();
                if path.is_file() {
                    found.push(path.strip_prefix(&root).unwrap().to_str().unwrap().replace('\\', "/"));
                }
            }
        }
        found.sort();
        let mut listed: Vec<String> = FILES.iter().map(|f| f.path.to_owned()).collect();
        listed.sort();
        assert_eq!(listed, found);
        for f in FILES {
            let name = f.path.rsplit('/').next().unwrap();
            let ext = if name.contains('.') { name.rsplit('.').next().unwrap() } else { name };
            let expected = match ext {
                "html" => HTML,
                "js" => JS,
                "css" => "text/css; charset=utf-8",
                "wasm" => WASM,
                "data" | "binarypb" => BYTES,
                "md" => MARKDOWN,
                "LICENSE" => TEXT,
                other => panic!("{}: no content type for .{other}", f.path),
            };
            assert_eq!(f.content_type, expected, "{}", f.path);
        }
    }

    /// Only the studio, which runs the face tracker, may compile WebAssembly (and evaluate its bindings).
    #[test]
    fn only_the_studio_page_allows_webassembly() {
        let policy = |path: &str| {
            let response = serve(file(path).unwrap(), &HeaderMap::new());
            response.headers()[header::CONTENT_SECURITY_POLICY].to_str().unwrap().to_owned()
        };
        assert!(policy("studio.html").contains("script-src 'self' 'unsafe-eval' 'wasm-unsafe-eval';"));
        for page in ["index.html", "room.html"] {
            assert_eq!(policy(page), CONTENT_SECURITY_POLICY);
            assert!(!policy(page).contains("wasm"));
        }
        assert_eq!(
            STUDIO_CONTENT_SECURITY_POLICY.replace(" 'unsafe-eval' 'wasm-unsafe-eval'", ""),
            CONTENT_SECURITY_POLICY,
            "the studio's policy is the others' but for WebAssembly and its bindings"
        );
        let wasm = file("vendor/face_mesh/face_mesh_solution_simd_wasm_bin.wasm").unwrap();
        assert_eq!(wasm.content_type, "application/wasm");
        assert_eq!(&wasm.bytes[..4], b"\0asm");
    }

    #[test]
    fn the_etags_differ_between_files_and_a_matching_one_answers_304() {
        let a = etag(file("js/wire.js").unwrap());
        assert_ne!(a, etag(file("js/deform.js").unwrap()));
        let mut request = HeaderMap::new();
        request.insert(header::IF_NONE_MATCH, HeaderValue::from_str(a).unwrap());
        assert_eq!(serve(file("js/wire.js").unwrap(), &request).status(), StatusCode::NOT_MODIFIED);
        assert_eq!(serve(file("js/wire.js").unwrap(), &HeaderMap::new()).status(), StatusCode::OK);
    }
}
