//! The report as data: sections with text, a figure, tables and checked numbers, written as
//! Markdown. Checks carry their bound, so the report states what each number was held to and
//! the quick run's test asserts the same bounds.

use std::fmt::Write;

/// A number held to a bound stated in the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Stable name, `section/quantity`, that tests look up.
    pub name: String,
    pub value: f64,
    pub bound: Bound,
}

/// What a checked number must satisfy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    Below(f64),
    Above(f64),
    Within(f64, f64),
}

impl Bound {
    pub fn holds(&self, v: f64) -> bool {
        match *self {
            Bound::Below(b) => v < b,
            Bound::Above(b) => v > b,
            Bound::Within(lo, hi) => (lo..=hi).contains(&v),
        }
    }

    fn describe(&self) -> String {
        match *self {
            Bound::Below(b) => format!("< {}", num(b)),
            Bound::Above(b) => format!("> {}", num(b)),
            Bound::Within(lo, hi) => format!("{} … {}", num(lo), num(hi)),
        }
    }
}

impl Check {
    pub fn new(name: impl Into<String>, value: f64, bound: Bound) -> Self {
        Check {
            name: name.into(),
            value,
            bound,
        }
    }

    pub fn passed(&self) -> bool {
        self.bound.holds(self.value)
    }
}

/// A table: a header row and rows of cells already formatted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(header: &[&str]) -> Self {
        Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// A table whose header is written as its Markdown row reads: `"a | b | c"`.
    pub fn columns(header: &str) -> Self {
        let cells: Vec<&str> = header.split(" | ").collect();
        Table::new(&cells)
    }

    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    fn markdown(&self, out: &mut String) {
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        out.push_str(&line(&self.header));
        out.push_str(&line(&vec!["---".to_string(); self.header.len()]));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out.push('\n');
    }
}

/// One test of the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Section {
    pub title: String,
    /// What was run and why, as Markdown paragraphs.
    pub text: String,
    /// Figure file names in the report's directory.
    pub figures: Vec<String>,
    pub tables: Vec<Table>,
    pub checks: Vec<Check>,
    /// What the TecPIV paper reported for the same test, where it says.
    pub paper: Option<String>,
    /// Seconds the section took to compute.
    pub seconds: f64,
}

impl Section {
    pub fn new(title: &str, text: impl Into<String>) -> Self {
        Section {
            title: title.into(),
            text: text.into(),
            ..Section::default()
        }
    }

    pub fn check(&mut self, name: &str, value: f64, bound: Bound) {
        self.checks.push(Check::new(name, value, bound));
    }

    pub fn markdown(&self, out: &mut String) {
        let _ = writeln!(out, "## {}\n\n{}\n", self.title, self.text.trim());
        for f in &self.figures {
            let _ = writeln!(out, "![{}]({f})\n", self.title);
        }
        for t in &self.tables {
            t.markdown(out);
        }
        if let Some(p) = &self.paper {
            let _ = writeln!(out, "Paper: {p}\n");
        }
        if !self.checks.is_empty() {
            let mut t = Table::new(&["check", "value", "bound", "holds"]);
            for c in &self.checks {
                t.row(vec![
                    format!("`{}`", c.name),
                    num(c.value),
                    c.bound.describe(),
                    if c.passed() { "yes" } else { "**no**" }.into(),
                ]);
            }
            t.markdown(out);
        }
        let _ = writeln!(out, "*Computed in {:.1} s.*\n", self.seconds);
    }
}

/// A number with four significant digits.
pub fn num(v: f64) -> String {
    crate::render::axes::significant(v, 4)
}

/// Values as written in a sentence: `8, 16, 32`.
pub fn list(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    items.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_and_numbers() {
        assert!(Bound::Below(1.0).holds(0.5) && !Bound::Below(1.0).holds(1.0));
        assert!(Bound::Within(1.0, 2.0).holds(2.0) && !Bound::Above(3.0).holds(2.0));
        assert_eq!(num(0.0001234), "1.234e-4");
        let t = Table::columns("max |Δ| (px) | RMS (px)");
        assert_eq!(t.header, ["max |Δ| (px)", "RMS (px)"]);
        assert_eq!(list(&[8.0, 16.5, 2000.0]), "8, 16.5, 2000");
    }
}
