//! One module per subcommand; each exposes `Args` (clap) and `run`, and writes what it prints
//! through a locked standard output with `?`, so that a reader that closes the pipe early
//! (`arcgen bench | head -4`) ends the command quietly (`main` maps the broken pipe to
//! success) instead of panicking in `println!`.

pub mod bench;
pub mod calibrate;
pub mod dynamics;
pub mod export;
pub mod inspect;
pub mod schedule;
pub mod simulate;

/// Parses a whole number in `min..=max` for a numeric option, with a message that says what
/// is allowed (clap puts the option's name and the value before it). Options parsed with it
/// take `allow_negative_numbers`, so `--cycles -5` reaches this message rather than clap's
/// "unexpected argument".
pub fn whole_in(text: &str, min: u64, max: u64) -> Result<u64, String> {
    let wanted = if max == u64::MAX {
        format!("a whole number ≥ {min}")
    } else {
        format!("a whole number from {min} to {max}")
    };
    let value: i128 = text.trim().replace('_', "").parse().map_err(|_| format!("expected {wanted}"))?;
    if value < i128::from(min) || value > i128::from(max) {
        return Err(format!("{value} is out of range: expected {wanted}"));
    }
    Ok(value as u64)
}

#[cfg(test)]
mod tests {
    use super::whole_in;

    #[test]
    fn whole_numbers_are_range_checked_with_a_message() {
        assert_eq!(whole_in("10", 1, 10), Ok(10));
        assert_eq!(whole_in("1_000", 1, 10_000), Ok(1000));
        assert!(whole_in("0", 1, 10).unwrap_err().contains("0 is out of range: expected a whole number from 1 to 10"));
        assert!(whole_in("-5", 1, u64::MAX).unwrap_err().contains("-5 is out of range: expected a whole number ≥ 1"));
        assert!(whole_in("1.5", 1, 10).unwrap_err().contains("expected a whole number"));
        assert!(whole_in("99999999999999999999999999999999999999999", 0, u64::MAX).is_err());
    }
}
