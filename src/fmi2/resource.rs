//! `fmuResourceLocation`: a `file:` URI (RFC 8089) to a local directory path.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::PathBuf;

/// Decode `file:///p`, `file://localhost/p` and `file:/p` to `/p`, with `%xx` escapes turned
/// back into bytes (so `%20` spaces and percent-encoded UTF-8 come back as they were).
/// Raw non-ASCII bytes, spaces, `#` and `?` pass through unchanged: some importers do not
/// encode them, and a resource path has no query or fragment.
pub(crate) fn resource_path(uri: &[u8]) -> Result<PathBuf, &'static str> {
    let rest = strip_prefix_ignore_case(uri, b"file:").ok_or("only file: URIs are supported")?;
    let path = if let Some(authority_and_path) = rest.strip_prefix(b"//") {
        let slash = authority_and_path
            .iter()
            .position(|&byte| byte == b'/')
            .ok_or("a file:// URI needs a path after the host")?;
        let (host, path) = authority_and_path.split_at(slash);
        if !(host.is_empty() || host.eq_ignore_ascii_case(b"localhost")) {
            return Err("file URIs on another host are not supported");
        }
        path
    } else if rest.starts_with(b"/") {
        rest
    } else {
        return Err("the file: URI has no absolute path");
    };
    Ok(PathBuf::from(OsString::from_vec(percent_decode(path)?)))
}

fn strip_prefix_ignore_case<'a>(text: &'a [u8], prefix: &[u8]) -> Option<&'a [u8]> {
    (text.len() >= prefix.len() && text[..prefix.len()].eq_ignore_ascii_case(prefix))
        .then(|| &text[prefix.len()..])
}

fn percent_decode(text: &[u8]) -> Result<Vec<u8>, &'static str> {
    let hex = |byte: u8| (byte as char).to_digit(16).map(|digit| digit as u8);
    let mut out = Vec::with_capacity(text.len());
    let mut bytes = text.iter().copied();
    while let Some(byte) = bytes.next() {
        if byte == b'%' {
            let high = bytes.next().and_then(hex);
            let low = bytes.next().and_then(hex);
            match (high, low) {
                (Some(high), Some(low)) => out.push(high << 4 | low),
                _ => return Err("malformed %-escape in the URI"),
            }
        } else {
            out.push(byte);
        }
    }
    if out.contains(&0) {
        return Err("the URI decodes to a path containing NUL");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decoded(uri: &str) -> Result<String, &'static str> {
        resource_path(uri.as_bytes()).map(|path| path.to_str().unwrap().to_owned())
    }

    #[test]
    fn the_three_spellings_of_a_local_file_uri() {
        assert_eq!(
            decoded("file:///tmp/a/resources"),
            Ok("/tmp/a/resources".into())
        );
        assert_eq!(
            decoded("file:/tmp/a/resources/"),
            Ok("/tmp/a/resources/".into())
        );
        assert_eq!(decoded("file://localhost/tmp/a"), Ok("/tmp/a".into()));
        assert_eq!(decoded("FILE:///tmp"), Ok("/tmp".into()));
    }

    #[test]
    fn escapes_spaces_and_non_ascii() {
        assert_eq!(
            decoded("file:///tmp/with%20space/umlaut_%C3%BC/hash%23pct%2541"),
            Ok("/tmp/with space/umlaut_ü/hash#pct%41".into())
        );
        assert_eq!(
            decoded("file:///tmp/with space/umlaut_ü/hash#x"),
            Ok("/tmp/with space/umlaut_ü/hash#x".into())
        );
    }

    #[test]
    fn what_is_refused() {
        assert!(decoded("http://example.org/x").is_err());
        assert!(decoded("file://otherhost/x").is_err());
        assert!(decoded("file:relative/x").is_err());
        assert!(decoded("file:///bad%2").is_err());
        assert!(decoded("file:///bad%zz").is_err());
        assert!(decoded("file:///nul%00").is_err());
    }
}
