//! The unit of every scenario key, read from the documentation's tables.

/// The unit of scenario key `key` (dotted, as `--set` and `--vary` take it), read from the
/// tables of `docs/scenario-format.md` and `docs/sensing.md` (compiled in, so the docs stay the
/// one source): "–" for numbers without unit, `None` for a key the tables do not list.
pub fn unit_of(key: &str) -> Option<&'static str> {
    static UNITS: std::sync::OnceLock<std::collections::HashMap<String, &'static str>> =
        std::sync::OnceLock::new();
    UNITS
        .get_or_init(|| {
            let mut units = unit_tables(include_str!("../../../../docs/scenario-format.md"), "");
            units.extend(unit_tables(
                include_str!("../../../../docs/sensing.md"),
                "sensors",
            ));
            units
        })
        .get(key)
        .copied()
}

/// `prefix.key → unit` from the Markdown tables of `doc` whose header has a `unit` column; the
/// prefix is the table named (`` `[planner.rrt]` ``) by the nearest heading or line above the
/// table, or `default_prefix` (after a heading that names none).
pub(crate) fn unit_tables(
    doc: &'static str,
    default_prefix: &str,
) -> std::collections::HashMap<String, &'static str> {
    let mut out = std::collections::HashMap::new();
    let mut prefix = default_prefix.to_string();
    let mut unit_col: Option<usize> = None;
    for line in doc.lines() {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if !line.starts_with('|') {
            unit_col = None;
            // A heading or a line naming a table: `[name]` or `[[name]]` in backticks.
            let named = line.split('`').nth(1).filter(|s| s.starts_with('['));
            if line.starts_with('#') || (named.is_some() && line.trim().starts_with('`')) {
                prefix = match named {
                    Some(n) => n.trim_matches(|c| c == '[' || c == ']').to_string(),
                    None => default_prefix.to_string(),
                };
            }
            continue;
        }
        if cells.first() == Some(&"key") {
            unit_col = cells.iter().position(|c| *c == "unit");
            continue;
        }
        let (Some(col), Some(key)) = (unit_col, cells.first()) else {
            continue;
        };
        let (Some(key), Some(unit)) = (
            key.strip_prefix('`').and_then(|k| k.strip_suffix('`')),
            cells.get(col),
        ) else {
            continue;
        };
        if key.starts_with('[') || unit.is_empty() {
            continue;
        }
        let full = if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        };
        out.insert(full, *unit);
    }
    out
}

#[cfg(test)]
mod unit_tests {
    use super::unit_of;

    #[test]
    fn units_come_from_the_format_tables() {
        assert_eq!(unit_of("controller.mpc.obstacle_margin"), Some("m"));
        assert_eq!(unit_of("controller.mpc.rate_hz"), Some("Hz"));
        assert_eq!(unit_of("planner.rrt.step"), Some("m"));
        assert_eq!(unit_of("planner.time_limit"), Some("s"));
        assert_eq!(unit_of("perception.latency"), Some("s"));
        assert_eq!(unit_of("perception.dropout"), Some("–"));
        assert_eq!(unit_of("sensors.imu.gyro_noise"), Some("rad/s/√Hz"));
        assert_eq!(unit_of("controller.mpc.no_such_key"), None);
    }
}
