//! The view flags the picture commands share: `--view AZIMUTH,ELEVATION` parsed, and the
//! upright rule's notes printed.

/// `--view AZIMUTH,ELEVATION` in degrees (finite numbers).
pub(crate) fn parse_view(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("expected AZIMUTH,ELEVATION in degrees, e.g. 30,20, got `{s}`");
    let (a, e) = s.split_once(',').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let e: f64 = e.trim().parse().map_err(|_| bad())?;
    if !a.is_finite() || !e.is_finite() {
        return Err(bad());
    }
    Ok((a, e))
}

/// Prints the upright rule's ambiguities (`--up auto`) as notes on stderr.
pub(crate) fn print_view_notes(o: Option<&crate::render::Orientation>) {
    for n in o.map(|o| o.notes.as_slice()).unwrap_or_default() {
        eprintln!("sphereshape: note: view: {n}");
    }
}
