//! `fmuResourceLocation`: a `file:` URI (RFC 8089) to a local directory path, on every
//! platform the library is built for.
//!
//! The `url` crate does the URI grammar and the file-path conversion: on Windows it turns
//! `file:///C:/a%20b` into `C:\a b` and `file://server/share/x` into the UNC path
//! `\\server\share\x`; on Unix it accepts `file:///p`, `file://localhost/p` and `file:/p`
//! and refuses other hosts. Before parsing, bytes that some importers leave unencoded are
//! escaped, so that they come back as they were: raw non-ASCII bytes, spaces, and `#` and
//! `?` (a resource path has no fragment or query). A `%` that starts no valid escape is
//! refused, as it is not a URI.

use std::path::PathBuf;

use url::Url;

pub(crate) fn resource_path(uri: &[u8]) -> Result<PathBuf, &'static str> {
    if !uri.get(..5).is_some_and(|scheme| scheme.eq_ignore_ascii_case(b"file:")) {
        return Err("only file: URIs are supported");
    }
    // The URL standard reads `file:relative/x` as `file:///relative/x`; RFC 8089 has no
    // relative file URIs, and guessing a directory would load the wrong resources.
    if uri.get(5) != Some(&b'/') {
        return Err("the file: URI has no absolute path");
    }
    let escaped = escape_unencoded(uri)?;
    let url = Url::parse(&escaped).map_err(|_| "the file: URI does not parse")?;
    if url.cannot_be_a_base() || !url.path().starts_with('/') {
        return Err("the file: URI has no absolute path");
    }
    let path = url
        .to_file_path()
        .map_err(|()| "the file: URI names no local path (another host, or not absolute)")?;
    if path.as_os_str().as_encoded_bytes().contains(&0) {
        return Err("the URI decodes to a path containing NUL");
    }
    Ok(path)
}

/// `uri` as ASCII text with every byte the URI grammar would misread percent-encoded.
fn escape_unencoded(uri: &[u8]) -> Result<String, &'static str> {
    let mut text = String::with_capacity(uri.len());
    for (at, &byte) in uri.iter().enumerate() {
        match byte {
            b'%' => {
                let escape = uri.get(at + 1..at + 3);
                if !escape.is_some_and(|digits| digits.iter().all(u8::is_ascii_hexdigit)) {
                    return Err("malformed %-escape in the URI");
                }
                text.push('%');
            }
            b' ' | b'#' | b'?' | 0x80..=0xff | 0..=0x1f | 0x7f => {
                text.push_str(&format!("%{byte:02X}"));
            }
            _ => text.push(char::from(byte)),
        }
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decoded(uri: &str) -> Result<String, &'static str> {
        resource_path(uri.as_bytes()).map(|path| path.to_str().unwrap().to_owned())
    }

    #[cfg(unix)]
    #[test]
    fn the_three_spellings_of_a_local_file_uri() {
        assert_eq!(decoded("file:///tmp/a/resources"), Ok("/tmp/a/resources".into()));
        assert_eq!(decoded("file:/tmp/a/resources/"), Ok("/tmp/a/resources/".into()));
        assert_eq!(decoded("file://localhost/tmp/a"), Ok("/tmp/a".into()));
        assert_eq!(decoded("FILE:///tmp"), Ok("/tmp".into()));
    }

    #[cfg(unix)]
    #[test]
    fn escapes_spaces_and_non_ascii() {
        assert_eq!(
            decoded("file:///tmp/with%20space/umlaut_%C3%BC/hash%23pct%2541"),
            Ok("/tmp/with space/umlaut_ü/hash#pct%41".into())
        );
        assert_eq!(
            decoded("file:///tmp/with space/umlaut_ü/hash#x?y"),
            Ok("/tmp/with space/umlaut_ü/hash#x?y".into())
        );
    }

    #[cfg(windows)]
    #[test]
    fn drive_letters_and_unc_shares() {
        assert_eq!(
            decoded("file:///C:/Program%20Files/x/resources"),
            Ok(r"C:\Program Files\x\resources".into())
        );
        assert_eq!(decoded("file:///c:/with space/ü"), Ok(r"c:\with space\ü".into()));
        assert_eq!(decoded("file:/C:/a/b"), Ok(r"C:\a\b".into()));
        assert_eq!(
            decoded("file://server/share/fmu%20x/resources"),
            Ok(r"\\server\share\fmu x\resources".into())
        );
    }

    #[test]
    fn what_is_refused() {
        assert!(decoded("http://example.org/x").is_err());
        #[cfg(unix)]
        assert!(decoded("file://otherhost/x").is_err());
        assert!(decoded("file:relative/x").is_err());
        assert!(decoded("file:///bad%2").is_err());
        assert!(decoded("file:///bad%zz").is_err());
        assert!(decoded("file:///nul%00").is_err());
    }
}
