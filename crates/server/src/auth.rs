//! Who may do what: room tokens (join to publish, view for private rooms), compared in constant
//! time, and the browser `Origin` allow-list that keeps other web pages from opening sockets with a
//! visitor's network position.

use std::fmt;

use subtle::ConstantTimeEq;

/// A secret: 16 random bytes written as 32 lowercase hex digits.
#[derive(Clone)]
pub struct Token(String);

impl fmt::Debug for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Never print a secret into a log by accident.
        f.write_str("Token(…)")
    }
}

/// The operating system's random source failed (nothing safe can be issued then).
#[derive(Debug)]
pub struct RandomError(pub getrandom::Error);

impl fmt::Display for RandomError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot make a token: the system's random source failed: {}", self.0)
    }
}

impl std::error::Error for RandomError {}

impl Token {
    /// A fresh random token.
    pub fn random() -> Result<Token, RandomError> {
        crate::hex::random::<16>().map(Token)
    }

    /// A token with a known value (configuration, tests).
    pub fn from_secret(secret: impl Into<String>) -> Token {
        Token(secret.into())
    }

    /// The secret, to hand to the room's creator.
    pub fn expose(&self) -> &str {
        &self.0
    }

    /// Whether `offered` is this token. The time taken does not depend on where they differ
    /// (it does depend on the lengths, which are not secret: every issued token has 32 digits).
    pub fn matches(&self, offered: &str) -> bool {
        bool::from(self.0.as_bytes().ct_eq(offered.as_bytes()))
    }
}

/// What a room keeps of a token: its SHA-256, never the secret (a cluster shares rooms through
/// NATS, where no secret should sit). Tokens are 128 random bits, so an unsalted hash is enough.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct TokenHash([u8; 32]);

impl fmt::Debug for TokenHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("TokenHash(…)")
    }
}

impl TokenHash {
    /// The hash of `secret`.
    pub fn of(secret: &str) -> TokenHash {
        use sha2::Digest;
        TokenHash(sha2::Sha256::digest(secret.as_bytes()).into())
    }

    /// Whether `offered` hashes to this. Constant time in where the hashes differ.
    pub fn matches(&self, offered: &str) -> bool {
        bool::from(TokenHash::of(offered).0.ct_eq(&self.0))
    }

    /// As 64 lowercase hex digits (the cluster's room records).
    pub fn to_hex(self) -> String {
        crate::hex::encode(&self.0)
    }

    /// From 64 hex digits; `None` for anything else.
    pub fn from_hex(hex: &str) -> Option<TokenHash> {
        crate::hex::decode(hex)?.try_into().ok().map(TokenHash)
    }
}

impl Token {
    /// What a room keeps of it.
    pub fn hash(&self) -> TokenHash {
        TokenHash::of(&self.0)
    }
}

/// Which browser origins may open WebSockets.
#[derive(Clone, Debug, Default)]
pub struct OriginPolicy {
    allowed: Vec<String>,
    any: bool,
}

impl OriginPolicy {
    /// From the configuration's `allowed_origins`.
    pub fn new(allowed: &[String]) -> Self {
        OriginPolicy {
            any: allowed.iter().any(|o| o == "*"),
            allowed: allowed.iter().map(|o| o.trim_end_matches('/').to_ascii_lowercase()).collect(),
        }
    }

    /// Whether a request with this `Origin` (if any) and `Host` (if any) may proceed: no `Origin`
    /// (not a browser), the server's own origin, or one on the list.
    pub fn allows(&self, origin: Option<&str>, host: Option<&str>) -> bool {
        let Some(origin) = origin else { return true };
        if self.any {
            return true;
        }
        let origin = origin.trim_end_matches('/').to_ascii_lowercase();
        let authority = origin.split_once("://").map(|(_, rest)| rest);
        if let (Some(authority), Some(host)) = (authority, host)
            && authority == host.to_ascii_lowercase()
        {
            return true;
        }
        self.allowed.contains(&origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn token_hashes_match_their_token_and_round_trip_as_hex() {
        let t = Token::random().unwrap();
        let h = t.hash();
        assert!(h.matches(t.expose()));
        assert!(!h.matches(&t.expose()[1..]));
        assert!(!h.matches(""));
        assert_eq!(TokenHash::from_hex(&h.to_hex()), Some(h));
        // The SHA-256 of "abc" (FIPS 180-2's example).
        let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        assert_eq!(TokenHash::of("abc").to_hex(), abc);
        assert_eq!(TokenHash::from_hex(&abc[1..]), None);
        assert_eq!(TokenHash::from_hex(&abc.replace('b', "g")), None);
    }

    #[test]
    fn tokens_match_only_themselves() {
        let t = Token::random().unwrap();
        assert_eq!(t.expose().len(), 32);
        assert!(t.matches(t.expose()));
        assert!(!t.matches(""));
        assert!(!t.matches(&t.expose()[..31]));
        let mut other = t.expose().to_owned().into_bytes();
        other[31] = if other[31] == b'0' { b'1' } else { b'0' };
        assert!(!t.matches(std::str::from_utf8(&other).unwrap()));
        assert_ne!(Token::random().unwrap().expose(), t.expose());
    }

    #[test]
    fn origins_own_host_or_listed() {
        let p = OriginPolicy::new(&["https://meet.example.org".to_owned()]);
        assert!(p.allows(None, Some("x")));
        assert!(p.allows(Some("http://127.0.0.1:8080"), Some("127.0.0.1:8080")));
        assert!(p.allows(Some("https://MEET.example.org/"), Some("127.0.0.1:8080")));
        assert!(!p.allows(Some("https://evil.example"), Some("127.0.0.1:8080")));
        assert!(!p.allows(Some("null"), None));
        assert!(OriginPolicy::new(&["*".to_owned()]).allows(Some("https://evil.example"), None));
    }
}
