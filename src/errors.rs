//! Numbers and user text as error messages show them: short, whatever the input.
//!
//! Every floor quotes values in its errors (a sequence's field, a shape's parameter), so
//! the quoting lives on the ground floor, below all of them.

/// A user's text quoted for a message, cut to 40 characters so a huge value cannot make a
/// huge message.
pub fn quote(s: &str) -> String {
    const KEEP: usize = 40;
    match s.char_indices().nth(KEEP) {
        Some((i, _)) => format!("{:?}… ({} bytes)", &s[..i], s.len()),
        None => format!("{s:?}"),
    }
}

/// A number for a message: plain when it reads well, in exponent form when it is very
/// large or very small (`1e30`, not thirty-one digits).
pub fn show(v: f32) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
