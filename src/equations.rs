//! Reading a generated `EQUATIONS.md` back: its sections and `let` statements, and the
//! transitive definition of one quantity down to the inputs (what `arcgen inspect` prints).

use std::collections::{BTreeSet, HashMap};

/// One `### key` section of the listing.
#[derive(Clone, Debug)]
pub struct Section {
    /// Quantity key, e.g. `tau_3`, `f_2^7`.
    pub key: String,
    /// The heading's text below the key (the equation and its op count).
    pub summary: String,
    /// `(name, statement)` pairs in order.
    pub statements: Vec<(String, String)>,
}

/// A parsed listing.
#[derive(Clone, Debug)]
pub struct Listing {
    /// Sections in file order.
    pub sections: Vec<Section>,
    defined: HashMap<String, (usize, usize)>,
}

/// Operation counts of printed statements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ops {
    /// Multiplications.
    pub mul: usize,
    /// Additions and subtractions.
    pub add: usize,
    /// Negations.
    pub neg: usize,
    /// Sines and cosines.
    pub trig: usize,
}

impl Listing {
    /// Parses the text of an `EQUATIONS.md`.
    pub fn parse(text: &str) -> Listing {
        let mut sections: Vec<Section> = Vec::new();
        let mut in_code = false;
        let mut pending = String::new();
        for line in text.lines() {
            if let Some(key) = line.strip_prefix("### ") {
                sections.push(Section { key: key.trim().to_string(), summary: String::new(), statements: vec![] });
            } else if line.starts_with("```") {
                in_code = !in_code;
            } else if let Some(section) = sections.last_mut() {
                if in_code {
                    pending.push_str(line.trim());
                    pending.push(' ');
                    if line.trim_end().ends_with(';') {
                        let stmt = pending.trim().to_string();
                        pending.clear();
                        if let Some(name) = stmt.strip_prefix("let ").and_then(|s| s.split_whitespace().next()) {
                            section.statements.push((name.to_string(), stmt));
                        }
                    }
                } else if section.summary.is_empty() && !line.trim().is_empty() {
                    section.summary = line.trim().to_string();
                }
            }
        }
        let mut defined = HashMap::new();
        for (i, s) in sections.iter().enumerate() {
            for (j, (name, _)) in s.statements.iter().enumerate() {
                defined.entry(name.clone()).or_insert((i, j));
            }
        }
        Listing { sections, defined }
    }

    /// Finds a quantity by key (`tau_3`, `f_2^7`, `F_4`) or a scalar by name (`v3_2`).
    pub fn find(&self, query: &str) -> Option<Vec<(usize, usize)>> {
        if let Some(i) = self.sections.iter().position(|s| s.key == query) {
            return Some((0..self.sections[i].statements.len()).map(|j| (i, j)).collect());
        }
        self.defined.get(query).map(|&p| vec![p])
    }

    /// The statements `roots` depend on, transitively, with the roots, in file order; and the
    /// inputs they read.
    pub fn closure(&self, roots: &[(usize, usize)]) -> (Vec<(usize, usize)>, BTreeSet<String>) {
        let mut seen: BTreeSet<(usize, usize)> = BTreeSet::new();
        let mut inputs = BTreeSet::new();
        let mut stack: Vec<(usize, usize)> = roots.to_vec();
        while let Some(p) = stack.pop() {
            if !seen.insert(p) {
                continue;
            }
            let stmt = &self.sections[p.0].statements[p.1].1;
            let rhs = stmt.split_once('=').map_or("", |(_, r)| r);
            for word in identifiers(rhs) {
                match self.defined.get(word) {
                    Some(&d) => stack.push(d),
                    None if word != "sin" && word != "cos" => {
                        inputs.insert(word.to_string());
                    }
                    None => {}
                }
            }
        }
        (seen.into_iter().collect(), inputs)
    }

    /// The statement at a position.
    pub fn statement(&self, p: (usize, usize)) -> &str {
        &self.sections[p.0].statements[p.1].1
    }
}

fn identifiers(expr: &str) -> impl Iterator<Item = &str> {
    expr.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|w| w.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_'))
}

/// Counts the operations of a statement as emitted: `*`, `+`, binary `-`, unary `-`, `.sin()`/`.cos()`.
pub fn count_ops(stmt: &str) -> Ops {
    let rhs = stmt.split_once('=').map_or("", |(_, r)| r);
    let mut ops = Ops::default();
    let mut operand_before = false;
    for (i, c) in rhs.char_indices() {
        match c {
            '*' => ops.mul += 1,
            '+' => ops.add += 1,
            '-' if operand_before => ops.add += 1,
            '-' => ops.neg += 1,
            _ => {}
        }
        if !c.is_whitespace() {
            operand_before = c.is_ascii_alphanumeric() || c == '_' || c == ')' || c == '.';
        }
        if c == '.' && (rhs[i..].starts_with(".sin()") || rhs[i..].starts_with(".cos()")) {
            ops.trig += 1;
        }
    }
    ops
}
