//! Content-derived GUID and a reproducible `generationDateAndTime`.

use sha2::{Digest, Sha256};

use crate::{Error, FmiModelDescription, to_xml};

/// Fallback `generationDateAndTime` when `SOURCE_DATE_EPOCH` is unset: the Unix epoch, so
/// "unset" reads the same as `SOURCE_DATE_EPOCH=0`, and two builds of one tree are byte-equal.
pub const FALLBACK_GENERATION_DATE_AND_TIME: &str = "1970-01-01T00:00:00Z";

/// The GUID of a model description: the SHA-256 of its XML written with `guid=""` and
/// without `generationDateAndTime`, first 128 bits, formatted `{8-4-4-4-12}` in lowercase
/// hex. The version/variant bits are set as for an RFC 9562 version-8 ("custom") UUID, so
/// UUID-aware tools accept it. Everything else in the file feeds the hash: the GUID changes
/// exactly when the written interface does, and never with the build date.
pub fn content_guid(description: &FmiModelDescription) -> Result<String, Error> {
    let mut canonical = description.clone();
    canonical.guid.clear();
    canonical.generation_date_and_time = None;
    let digest = Sha256::digest(to_xml(&canonical)?.as_bytes());

    let mut bytes = [0u8; 16];
    bytes.copy_from_slice(&digest[..16]);
    bytes[6] = (bytes[6] & 0x0f) | 0x80; // version 8
    bytes[8] = (bytes[8] & 0x3f) | 0x80; // variant 10xx

    let hex: String = bytes.iter().map(|byte| format!("{byte:02x}")).collect();
    Ok(format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    ))
}

/// `generationDateAndTime` for this process: `SOURCE_DATE_EPOCH` (seconds since the Unix
/// epoch, the reproducible-builds convention) if set, else
/// [`FALLBACK_GENERATION_DATE_AND_TIME`]. A malformed value is an error, as that convention asks.
pub fn generation_date_and_time() -> Result<String, Error> {
    generation_date_and_time_from(std::env::var("SOURCE_DATE_EPOCH").ok().as_deref())
}

/// [`generation_date_and_time`] for a given value of `SOURCE_DATE_EPOCH` (`None`: unset).
pub fn generation_date_and_time_from(source_date_epoch: Option<&str>) -> Result<String, Error> {
    match source_date_epoch {
        None => Ok(FALLBACK_GENERATION_DATE_AND_TIME.to_owned()),
        Some(text) => text
            .trim()
            .parse::<i64>()
            .map(format_utc)
            .map_err(|_| Error::SourceDateEpoch(text.to_owned())),
    }
}

/// Seconds since 1970-01-01T00:00:00Z as ISO 8601 `YYYY-MM-DDThh:mm:ssZ` (proleptic Gregorian).
pub fn format_utc(seconds_since_epoch: i64) -> String {
    let days = seconds_since_epoch.div_euclid(86_400);
    let second_of_day = seconds_since_epoch.rem_euclid(86_400);
    let (year, month, day) = civil_date(days);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        second_of_day / 3600,
        second_of_day / 60 % 60,
        second_of_day % 60
    )
}

/// Calendar date of a day count since 1970-01-01, counted in 400-year eras starting on
/// 0000-03-01 so that the leap day falls at the end of each year.
fn civil_date(days_since_epoch: i64) -> (i64, u32, u32) {
    const DAYS_PER_ERA: i64 = 146_097;
    let days = days_since_epoch + 719_468; // days from 0000-03-01 to 1970-01-01
    let era = days.div_euclid(DAYS_PER_ERA);
    let day_of_era = days.rem_euclid(DAYS_PER_ERA);
    let year_of_era = (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_from_march = (5 * day_of_year + 2) / 153;
    let day = (day_of_year - (153 * month_from_march + 2) / 5 + 1) as u32;
    let month = if month_from_march < 10 {
        month_from_march + 3
    } else {
        month_from_march - 9
    } as u32;
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_known_instants() {
        assert_eq!(format_utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(format_utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(format_utc(1_700_000_000), "2023-11-14T22:13:20Z");
        assert_eq!(format_utc(4_107_542_399), "2100-02-28T23:59:59Z");
        assert_eq!(format_utc(-1), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn source_date_epoch_rules() {
        assert_eq!(
            generation_date_and_time_from(None).unwrap(),
            FALLBACK_GENERATION_DATE_AND_TIME
        );
        assert_eq!(
            generation_date_and_time_from(Some("1700000000")).unwrap(),
            "2023-11-14T22:13:20Z"
        );
        assert!(matches!(
            generation_date_and_time_from(Some("yesterday")),
            Err(Error::SourceDateEpoch(_))
        ));
    }
}
