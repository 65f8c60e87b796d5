//! A TOML reader that collects every problem instead of stopping at the first one.
//!
//! Configuration files are overlaid on the embedded defaults, so every key exists unless a user
//! file replaced an array of tables. Each leaf remembers which file set it, so that an error names
//! the file a person has to edit.

use std::collections::{BTreeMap, BTreeSet};
use toml::{Table, Value};

use super::ConfigIssue;

/// Which file set each dotted key of the merged document.
#[derive(Debug, Default, Clone)]
pub struct Origins {
    by_key: BTreeMap<String, String>,
    default_file: String,
}

impl Origins {
    pub fn new(default_file: &str) -> Origins {
        Origins {
            by_key: BTreeMap::new(),
            default_file: default_file.to_string(),
        }
    }

    /// The file that set `key`, or the nearest parent key, or the defaults.
    pub fn file_of(&self, key: &str) -> &str {
        let mut k = key;
        loop {
            if let Some(f) = self.by_key.get(k) {
                return f;
            }
            match k.rfind(['.', '[']) {
                Some(i) => k = &k[..i],
                None => return &self.default_file,
            }
        }
    }
}

/// Overlays `top` on `base`: tables merge key by key, every other value (arrays included) replaces.
pub fn overlay(base: &mut Table, top: Table, file: &str, prefix: &str, origins: &mut Origins) {
    for (key, value) in top {
        let path = join(prefix, &key);
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(t)) => overlay(b, t, file, &path, origins),
            (_, value) => {
                origins.by_key.insert(path, file.to_string());
                base.insert(key, value);
            }
        }
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Reads the keys of one table, remembering which were used so that the rest can be reported.
pub struct Section<'a> {
    path: String,
    table: Option<&'a Table>,
    used: BTreeSet<String>,
    origins: &'a Origins,
    issues: &'a mut Vec<ConfigIssue>,
}

impl<'a> Section<'a> {
    pub fn root(
        doc: &'a Table,
        name: &str,
        origins: &'a Origins,
        issues: &'a mut Vec<ConfigIssue>,
    ) -> Section<'a> {
        let table = match doc.get(name) {
            Some(Value::Table(t)) => Some(t),
            Some(_) => {
                issues.push(issue(origins, name, "must be a table".into()));
                None
            }
            None => {
                issues.push(issue(origins, name, "missing section".into()));
                None
            }
        };
        Section {
            path: name.to_string(),
            table,
            used: BTreeSet::new(),
            origins,
            issues,
        }
    }

    pub fn key_path(&self, key: &str) -> String {
        join(&self.path, key)
    }

    /// Records a problem with `key` of this section.
    pub fn problem(&mut self, key: &str, reason: impl Into<String>) {
        let p = self.key_path(key);
        self.issues.push(issue(self.origins, &p, reason.into()));
    }

    fn get(&mut self, key: &str) -> Option<&'a Value> {
        self.used.insert(key.to_string());
        let table = self.table?;
        match table.get(key) {
            Some(v) => Some(v),
            None => {
                self.problem(key, "missing key");
                None
            }
        }
    }

    pub fn has(&self, key: &str) -> bool {
        self.table.is_some_and(|t| t.contains_key(key))
    }

    pub fn f64(&mut self, key: &str) -> f64 {
        match self.get(key) {
            Some(v) => match as_f64(v) {
                Some(x) if x.is_finite() => x,
                Some(_) => {
                    self.problem(key, "must be a finite number");
                    f64::NAN
                }
                None => {
                    self.problem(key, format!("expected a number, found {}", v.type_str()));
                    f64::NAN
                }
            },
            None => f64::NAN,
        }
    }

    /// A number that must be strictly positive.
    pub fn positive(&mut self, key: &str) -> f64 {
        let x = self.f64(key);
        if x.is_finite() && x <= 0.0 {
            self.problem(key, format!("must be > 0, got {x}"));
        }
        x
    }

    /// A number that must be zero or positive.
    pub fn non_negative(&mut self, key: &str) -> f64 {
        let x = self.f64(key);
        if x.is_finite() && x < 0.0 {
            self.problem(key, format!("must be >= 0, got {x}"));
        }
        x
    }

    pub fn u64(&mut self, key: &str) -> u64 {
        match self.get(key) {
            Some(Value::Integer(i)) if *i >= 0 => *i as u64,
            Some(v) => {
                self.problem(
                    key,
                    format!("expected a non-negative integer, found {}", describe(v)),
                );
                0
            }
            None => 0,
        }
    }

    pub fn bool(&mut self, key: &str) -> bool {
        match self.get(key) {
            Some(Value::Boolean(b)) => *b,
            Some(v) => {
                self.problem(
                    key,
                    format!("expected true or false, found {}", describe(v)),
                );
                false
            }
            None => false,
        }
    }

    pub fn string(&mut self, key: &str) -> String {
        match self.get(key) {
            Some(Value::String(s)) => s.clone(),
            Some(v) => {
                self.problem(key, format!("expected a string, found {}", describe(v)));
                String::new()
            }
            None => String::new(),
        }
    }

    pub fn f64_array(&mut self, key: &str) -> Vec<f64> {
        match self.get(key) {
            Some(Value::Array(a)) => {
                let mut out = Vec::with_capacity(a.len());
                for (i, v) in a.iter().enumerate() {
                    match as_f64(v) {
                        Some(x) if x.is_finite() => out.push(x),
                        _ => {
                            self.problem(&format!("{key}[{i}]"), "expected a finite number");
                            out.push(f64::NAN);
                        }
                    }
                }
                out
            }
            Some(v) => {
                self.problem(
                    key,
                    format!("expected an array of numbers, found {}", describe(v)),
                );
                Vec::new()
            }
            None => Vec::new(),
        }
    }

    /// An array of strings.
    pub fn string_array(&mut self, key: &str) -> Vec<String> {
        self.array(key)
            .into_iter()
            .enumerate()
            .filter_map(|(i, v)| match v {
                Value::String(s) => Some(s),
                other => {
                    self.problem(
                        &format!("{key}[{i}]"),
                        format!("expected a string, found {}", describe(&other)),
                    );
                    None
                }
            })
            .collect()
    }

    /// An array of non-negative integers.
    pub fn u64_array(&mut self, key: &str) -> Vec<u64> {
        self.array(key)
            .into_iter()
            .enumerate()
            .filter_map(|(i, v)| match v {
                Value::Integer(n) if n >= 0 => Some(n as u64),
                other => {
                    self.problem(
                        &format!("{key}[{i}]"),
                        format!(
                            "expected a non-negative integer, found {}",
                            describe(&other)
                        ),
                    );
                    None
                }
            })
            .collect()
    }

    /// An array of any values.
    pub fn array(&mut self, key: &str) -> Vec<Value> {
        match self.get(key) {
            Some(Value::Array(a)) => a.clone(),
            Some(v) => {
                let d = describe(v);
                self.problem(key, format!("expected an array, found {d}"));
                Vec::new()
            }
            None => Vec::new(),
        }
    }

    /// An array of exactly three numbers (a vector or a diagonal).
    pub fn vec3(&mut self, key: &str) -> [f64; 3] {
        let a = self.f64_array(key);
        if a.len() == 3 {
            [a[0], a[1], a[2]]
        } else {
            if self.has(key) && !a.is_empty() {
                self.problem(key, format!("expected 3 numbers, found {}", a.len()));
            }
            [f64::NAN; 3]
        }
    }

    /// A sub-table `key` of this section.
    pub fn section(&mut self, key: &str) -> Section<'_> {
        let table = match self.get(key) {
            Some(Value::Table(t)) => Some(t),
            Some(v) => {
                let d = describe(v);
                self.problem(key, format!("expected a table, found {d}"));
                None
            }
            None => None,
        };
        Section {
            path: self.key_path(key),
            table,
            used: BTreeSet::new(),
            origins: self.origins,
            issues: self.issues,
        }
    }

    /// The tables of an array of tables `key` (e.g. `[[world.surface]]`); absent means empty.
    pub fn table_array(&mut self, key: &str) -> Vec<(String, &'a Table)> {
        self.used.insert(key.to_string());
        let Some(table) = self.table else {
            return Vec::new();
        };
        match table.get(key) {
            None => Vec::new(),
            Some(Value::Array(a)) => {
                let mut out = Vec::new();
                for (i, v) in a.iter().enumerate() {
                    match v {
                        Value::Table(t) => out.push((format!("{}[{i}]", self.key_path(key)), t)),
                        other => {
                            let d = describe(other);
                            self.problem(
                                &format!("{key}[{i}]"),
                                format!("expected a table, found {d}"),
                            )
                        }
                    }
                }
                out
            }
            Some(v) => {
                let d = describe(v);
                self.problem(key, format!("expected an array of tables, found {d}"));
                Vec::new()
            }
        }
    }

    /// A reader over one element returned by [`Section::table_array`].
    pub fn element(&mut self, path: String, table: &'a Table) -> Section<'_> {
        Section {
            path,
            table: Some(table),
            used: BTreeSet::new(),
            origins: self.origins,
            issues: self.issues,
        }
    }

    /// Reports every key of this table that was never read.
    pub fn finish(self) {
        let Some(table) = self.table else { return };
        for key in table.keys() {
            if !self.used.contains(key) {
                let p = join(&self.path, key);
                self.issues
                    .push(issue(self.origins, &p, "unknown key".to_string()));
            }
        }
    }
}

fn issue(origins: &Origins, key: &str, reason: String) -> ConfigIssue {
    ConfigIssue {
        file: origins.file_of(key).to_string(),
        key: key.to_string(),
        reason,
    }
}

fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("string \"{s}\""),
        Value::Integer(i) => format!("integer {i}"),
        Value::Float(f) => format!("float {f}"),
        Value::Boolean(b) => format!("boolean {b}"),
        other => other.type_str().to_string(),
    }
}
