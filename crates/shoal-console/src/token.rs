//! The console's access token and where the console may listen.
//!
//! A token is 128 random bits from the operating system, written as 32 lowercase hex digits
//! (or the first line of a file the operator keeps). Every API call and the WebSocket upgrade
//! must carry it (`Authorization: Bearer …`, `X-Shoal-Token: …` or `?token=…`); it is compared
//! in constant time, so the time of a refusal says nothing about how much of a guess was right.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use rand::TryRngCore;

/// Fewest characters a token read from a file may have: 16 hex digits are 64 bits.
pub const MIN_TOKEN_CHARS: usize = 16;

/// A console access token.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(…)") // never in a log by accident
    }
}

/// Why a token could not be had.
#[derive(Debug, thiserror::Error)]
pub enum TokenError {
    #[error("{}: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}, line 1: {problem}", file.display())]
    Invalid { file: PathBuf, problem: String },
    #[error("the operating system's random source failed: {0}")]
    Random(String),
}

impl Token {
    /// 128 bits from the operating system's random source, as 32 hex digits.
    pub fn random() -> Result<Self, TokenError> {
        let mut bytes = [0u8; 16];
        rand::rngs::OsRng
            .try_fill_bytes(&mut bytes)
            .map_err(|e| TokenError::Random(e.to_string()))?;
        Ok(Self(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// The first line of `file`, trimmed: at least [`MIN_TOKEN_CHARS`] characters from
    /// `[A-Za-z0-9_-]` (it goes in a URL's query and an HTTP header as it is).
    pub fn from_file(file: &Path) -> Result<Self, TokenError> {
        let text = std::fs::read_to_string(file).map_err(|source| TokenError::Io {
            file: file.to_path_buf(),
            source,
        })?;
        Self::parse(text.lines().next().unwrap_or("")).map_err(|problem| TokenError::Invalid {
            file: file.to_path_buf(),
            problem,
        })
    }

    /// A token given as text (see [`Token::from_file`]).
    pub fn parse(text: &str) -> Result<Self, String> {
        let t = text.trim();
        if t.chars().count() < MIN_TOKEN_CHARS {
            return Err(format!(
                "the token has {} character(s); at least {MIN_TOKEN_CHARS} are needed",
                t.chars().count()
            ));
        }
        if let Some(c) = t
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(format!(
                "the token has the character {c:?}; only A-Z, a-z, 0-9, '-' and '_' may be used"
            ));
        }
        Ok(Self(t.to_owned()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `given` is this token, in time independent of where they differ.
    pub fn matches(&self, given: &str) -> bool {
        constant_time_eq(self.0.as_bytes(), given.as_bytes())
    }
}

/// Equal slices, comparing every byte whatever the first difference (the length of the
/// expected token is no secret).
fn constant_time_eq(expected: &[u8], given: &[u8]) -> bool {
    let mut diff = u8::from(expected.len() != given.len());
    for (i, e) in expected.iter().enumerate() {
        diff |= e ^ given.get(i).copied().unwrap_or(!e);
    }
    std::hint::black_box(diff) == 0
}

/// Whether the console may listen on `addr`: a loopback address always; any other only when
/// the operator said so (`public`), since whoever reaches the page with the token commands
/// the fleet, and the page is plain HTTP (the token crosses the network in clear).
pub fn check_listen(addr: SocketAddr, public: bool) -> Result<(), String> {
    if addr.ip().is_loopback() || public {
        Ok(())
    } else {
        Err(format!(
            "{addr} is not a loopback address: whoever reaches the console with its token commands \
             the fleet, over plain HTTP. Listen on 127.0.0.1 (and reach it through an SSH tunnel), \
             or pass --console-public to listen there anyway"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_tokens_are_32_hex_digits_and_differ() {
        let a = Token::random().unwrap();
        let b = Token::random().unwrap();
        assert_eq!(a.as_str().len(), 32);
        assert!(a.as_str().chars().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
        assert_eq!(format!("{a:?}"), "Token(…)");
    }

    #[test]
    fn only_the_exact_token_matches() {
        let t = Token::parse("0123456789abcdef0123").unwrap();
        assert!(t.matches("0123456789abcdef0123"));
        assert!(!t.matches("0123456789abcdef012"));
        assert!(!t.matches("0123456789abcdef01234"));
        assert!(!t.matches("1123456789abcdef0123"));
        assert!(!t.matches(""));
    }

    #[test]
    fn a_token_file_must_hold_a_usable_token() {
        let dir = std::env::temp_dir().join(format!("shoal-console-token-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good");
        std::fs::write(&good, "  abcdefABCDEF0123-_xyz  \nignored\n").unwrap();
        assert_eq!(
            Token::from_file(&good).unwrap().as_str(),
            "abcdefABCDEF0123-_xyz"
        );
        let short = dir.join("short");
        std::fs::write(&short, "abc\n").unwrap();
        let e = Token::from_file(&short).unwrap_err().to_string();
        assert!(
            e.contains("short, line 1") && e.contains("at least 16"),
            "{e}"
        );
        let bad = dir.join("bad");
        std::fs::write(&bad, "abcdefabcdefabcdef&x=1\n").unwrap();
        let e = Token::from_file(&bad).unwrap_err().to_string();
        assert!(e.contains("'&'"), "{e}");
        let e = Token::from_file(&dir.join("missing"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn only_loopback_unless_public() {
        assert!(check_listen("127.0.0.1:8080".parse().unwrap(), false).is_ok());
        assert!(check_listen("[::1]:8080".parse().unwrap(), false).is_ok());
        let e = check_listen("0.0.0.0:8080".parse().unwrap(), false).unwrap_err();
        assert!(e.contains("--console-public"), "{e}");
        assert!(check_listen("0.0.0.0:8080".parse().unwrap(), true).is_ok());
    }
}
