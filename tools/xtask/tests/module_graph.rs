//! No crate of the workspace has a module circle. Each crate's modules are found from its
//! `src/` tree (the library, the binary and every `src/bin/` root) and the `mod` declarations
//! there, so modules moved into folders are followed without a list here; the firmware's
//! `firmware/src` counts as a crate. The import graph of a crate's modules comes from its `use`
//! declarations and from the paths in its code that start with `crate::`, `super::`, `self::`
//! or the name of a child module; a name that a module re-exports (`pub use`, also through a
//! glob) is followed to the module that defines it. Test code (`#[cfg(test)]` items) and macro
//! bodies (`$crate::` is the caller's) do not count.
//!
//! Two granularities are checked: files (an inline module belongs to its file) and the
//! crate's top-level modules (every submodule folded into its top-level module, `a::b::c` is
//! `a`; the crate root is a node of its own). A cycle is printed with the line of every use on
//! it.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::fs;
use std::path::{Path, PathBuf};

/// A token of Rust source: an identifier or keyword, a string literal's text, or one punctuation
/// character (`::` as one token), each with its line.
#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Str(String),
    PathSep,
    Punct(char),
}

/// The tokens of `src` with their lines: comments, character literals, lifetimes and numbers
/// are dropped.
fn lex(src: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    let ident_start = |ch: char| ch.is_alphabetic() || ch == '_';
    let ident_char = |ch: char| ch.is_alphanumeric() || ch == '_';
    while i < c.len() {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && c.get(i + 1) == Some(&'/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && c.get(i + 1) == Some(&'*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    line += usize::from(c[i] == '\n');
                    i += 1;
                }
            }
        } else if ch == '"' {
            let start_line = line;
            let mut s = String::new();
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    s.push(c[i]);
                    i += 1;
                }
                line += usize::from(c[i] == '\n');
                s.push(c[i]);
                i += 1;
            }
            i += 1;
            out.push((Tok::Str(s), start_line));
        } else if ch == '\'' {
            if c.get(i + 1) == Some(&'\\') {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
            } else {
                i += 1;
                while i < c.len() && ident_char(c[i]) {
                    i += 1;
                }
            }
        } else if ch.is_ascii_digit() {
            while i < c.len()
                && (ident_char(c[i])
                    || (c[i] == '.' && c.get(i + 1).is_some_and(|d| d.is_ascii_digit())))
            {
                i += 1;
            }
        } else if ident_start(ch) {
            let start = i;
            while i < c.len() && ident_char(c[i]) {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            let prefix = matches!(word.as_str(), "r" | "br" | "cr" | "b" | "c");
            let raw = matches!(word.as_str(), "r" | "br" | "cr");
            if prefix && c.get(i) == Some(&'\'') {
                // A byte literal: the next branch skips it as a character.
                continue;
            }
            if raw && matches!(c.get(i), Some('"') | Some('#')) {
                let mut hashes = 0;
                while c.get(i + hashes) == Some(&'#') {
                    hashes += 1;
                }
                if c.get(i + hashes) == Some(&'"') {
                    let start_line = line;
                    i += hashes + 1;
                    let mut s = String::new();
                    loop {
                        if i >= c.len() {
                            break;
                        }
                        if c[i] == '"' && (0..hashes).all(|k| c.get(i + 1 + k) == Some(&'#')) {
                            i += 1 + hashes;
                            break;
                        }
                        line += usize::from(c[i] == '\n');
                        s.push(c[i]);
                        i += 1;
                    }
                    out.push((Tok::Str(s), start_line));
                    continue;
                }
                if word == "r" && hashes == 1 && c.get(i + 1).is_some_and(|&d| ident_start(d)) {
                    // A raw identifier.
                    i += 1;
                    let start = i;
                    while i < c.len() && ident_char(c[i]) {
                        i += 1;
                    }
                    out.push((Tok::Ident(c[start..i].iter().collect()), line));
                    continue;
                }
            }
            if prefix && c.get(i) == Some(&'"') {
                // A byte or C string: the string branch takes it.
                continue;
            }
            out.push((Tok::Ident(word), line));
        } else if ch == ':' && c.get(i + 1) == Some(&':') {
            out.push((Tok::PathSep, line));
            i += 2;
        } else {
            out.push((Tok::Punct(ch), line));
            i += 1;
        }
    }
    out
}

/// One module of a crate.
#[derive(Debug)]
struct Module {
    /// The path from the crate root (empty for the root).
    path: Vec<String>,
    /// The file it is in (an inline module is in its parent's).
    file: PathBuf,
    /// The folder of its child modules' files.
    dir: PathBuf,
    parent: Option<usize>,
    children: BTreeMap<String, usize>,
    /// Items defined here (functions, types, constants, macros, ...).
    items: BTreeSet<String>,
    /// `pub use` names: the name and the path it stands for.
    reexports: BTreeMap<String, Vec<String>>,
    /// `pub use path::*` paths.
    globs: Vec<Vec<String>>,
    /// Every path used here, with the line.
    uses: Vec<(Vec<String>, usize)>,
}

/// A crate's modules, found from its root file.
struct Crate {
    name: String,
    modules: Vec<Module>,
    /// Files read as modules.
    files: BTreeSet<PathBuf>,
    /// Files of `#[cfg(test)]` modules, which are not followed.
    test_files: BTreeSet<PathBuf>,
    problems: Vec<String>,
}

const ITEM_KEYWORDS: [&str; 8] = [
    "fn", "struct", "enum", "trait", "type", "const", "static", "union",
];

impl Crate {
    fn load(name: String, root: &Path) -> Self {
        let mut krate = Crate {
            name,
            modules: Vec::new(),
            files: BTreeSet::new(),
            test_files: BTreeSet::new(),
            problems: Vec::new(),
        };
        let dir = root.parent().expect("a folder").to_path_buf();
        let id = krate.add(Vec::new(), root.to_path_buf(), dir, None);
        krate.load_file(id, root);
        krate
    }

    fn add(
        &mut self,
        path: Vec<String>,
        file: PathBuf,
        dir: PathBuf,
        parent: Option<usize>,
    ) -> usize {
        self.modules.push(Module {
            path,
            file,
            dir,
            parent,
            children: BTreeMap::new(),
            items: BTreeSet::new(),
            reexports: BTreeMap::new(),
            globs: Vec::new(),
            uses: Vec::new(),
        });
        let id = self.modules.len() - 1;
        if let Some(p) = parent {
            let name = self.modules[id]
                .path
                .last()
                .expect("a child has a name")
                .clone();
            self.modules[p].children.insert(name, id);
        }
        id
    }

    fn load_file(&mut self, id: usize, file: &Path) {
        self.files.insert(file.to_path_buf());
        let src = match fs::read_to_string(file) {
            Ok(s) => s,
            Err(e) => {
                self.problems.push(format!("{}: {e}", file.display()));
                return;
            }
        };
        let toks = lex(&src);
        self.items(id, file, &toks);
    }

    /// Reads the items of module `id` from `toks` (its file, or its inline block).
    fn items(&mut self, id: usize, file: &Path, toks: &[(Tok, usize)]) {
        let ident = |k: usize| match toks.get(k) {
            Some((Tok::Ident(s), _)) => Some(s.as_str()),
            _ => None,
        };
        let punct = |k: usize, p: char| matches!(toks.get(k), Some((Tok::Punct(q), _)) if *q == p);
        let sep = |k: usize| matches!(toks.get(k), Some((Tok::PathSep, _)));
        let (mut i, mut depth) = (0, 0usize);
        let (mut cfg_test, mut path_attr): (bool, Option<String>) = (false, None);
        while i < toks.len() {
            // Attributes.
            if punct(i, '#') && (punct(i + 1, '[') || (punct(i + 1, '!') && punct(i + 2, '['))) {
                let open = if punct(i + 1, '[') { i + 1 } else { i + 2 };
                let close = matching(toks, open);
                let body = &toks[open + 1..close];
                let words: Vec<&Tok> = body.iter().map(|(t, _)| t).collect();
                if words
                    == [
                        &Tok::Ident("cfg".into()),
                        &Tok::Punct('('),
                        &Tok::Ident("test".into()),
                        &Tok::Punct(')'),
                    ]
                {
                    cfg_test = true;
                }
                if let [Tok::Ident(p), Tok::Punct('='), Tok::Str(s)] = words.as_slice() {
                    if p == "path" {
                        path_attr = Some(s.clone());
                    }
                }
                i = close + 1;
                continue;
            }
            if cfg_test {
                if ident(i) == Some("mod") && punct(i + 2, ';') {
                    if let Some(name) = ident(i + 1) {
                        for f in self.child_files(id, file, name, path_attr.as_deref()) {
                            self.test_files.insert(f);
                        }
                    }
                }
                i = item_end(toks, i);
                cfg_test = false;
                path_attr = None;
                continue;
            }
            // Modules.
            if ident(i) == Some("mod") {
                if let Some(name) = ident(i + 1).map(str::to_string) {
                    let mut path = self.modules[id].path.clone();
                    path.push(name.clone());
                    if punct(i + 2, ';') {
                        let found: Vec<PathBuf> = self
                            .child_files(id, file, &name, path_attr.as_deref())
                            .into_iter()
                            .filter(|f| f.is_file())
                            .collect();
                        match found.as_slice() {
                            [f] => {
                                let f = f.clone();
                                let is_mod_rs = f.file_name().is_some_and(|n| n == "mod.rs");
                                let dir = if is_mod_rs || path_attr.is_some() {
                                    f.parent().expect("a folder").to_path_buf()
                                } else {
                                    self.modules[id].dir.join(&name)
                                };
                                let child = self.add(path, f.clone(), dir, Some(id));
                                self.load_file(child, &f);
                            }
                            _ => self.problems.push(format!(
                                "{}: mod {name}: {} files found",
                                file.display(),
                                found.len()
                            )),
                        }
                        i += 3;
                    } else if punct(i + 2, '{') {
                        let close = matching(toks, i + 2);
                        let dir = self.modules[id].dir.join(&name);
                        let child = self.add(path, file.to_path_buf(), dir, Some(id));
                        self.items(child, file, &toks[i + 3..close]);
                        i = close + 1;
                    } else {
                        i += 1;
                    }
                    path_attr = None;
                    continue;
                }
            }
            path_attr = None;
            // Macro definitions: their paths are the caller's.
            if ident(i) == Some("macro_rules") && punct(i + 1, '!') {
                if let Some(name) = ident(i + 2) {
                    self.modules[id].items.insert(name.to_string());
                }
                i = matching(toks, i + 3) + 1;
                continue;
            }
            if punct(i, '$') {
                i += 2;
                while sep(i) && ident(i + 1).is_some() {
                    i += 2;
                }
                continue;
            }
            // Use declarations.
            if ident(i) == Some("use") {
                let public = ident(i.wrapping_sub(1)) == Some("pub")
                    || (punct(i.wrapping_sub(1), ')') && {
                        let mut k = i - 1;
                        while k > 0 && !punct(k, '(') {
                            k -= 1;
                        }
                        ident(k.wrapping_sub(1)) == Some("pub")
                    });
                let mut end = i + 1;
                while end < toks.len() && !punct(end, ';') {
                    end += 1;
                }
                let line = toks[i].1;
                let mut trees = Vec::new();
                let start = if sep(i + 1) { i + 2 } else { i + 1 };
                use_tree(&toks[start..end], Vec::new(), &mut trees);
                for (path, alias) in trees {
                    let m = &mut self.modules[id];
                    if public {
                        match alias.as_deref() {
                            Some("*") => m.globs.push(path.clone()),
                            Some("_") => {}
                            Some(a) => {
                                m.reexports.insert(a.to_string(), path.clone());
                            }
                            None => {
                                if let Some(last) = path.last() {
                                    m.reexports.insert(last.clone(), path.clone());
                                }
                            }
                        }
                    }
                    m.uses.push((path, line));
                }
                i = end + 1;
                continue;
            }
            // Items defined here.
            if depth == 0 {
                if let Some(k) = ident(i) {
                    if ITEM_KEYWORDS.contains(&k) {
                        if let Some(name) = ident(i + 1) {
                            self.modules[id].items.insert(name.to_string());
                        }
                    }
                }
            }
            // Paths in code.
            if let Some(first) = ident(i) {
                if sep(i + 1) && !sep(i.wrapping_sub(1)) {
                    let mut path = vec![first.to_string()];
                    let mut k = i + 1;
                    while sep(k) {
                        match ident(k + 1) {
                            Some(s) => path.push(s.to_string()),
                            None => break,
                        }
                        k += 2;
                    }
                    self.modules[id].uses.push((path, toks[i].1));
                    i = k;
                    continue;
                }
            }
            if punct(i, '{') {
                depth += 1;
            } else if punct(i, '}') {
                depth = depth.saturating_sub(1);
            }
            i += 1;
        }
    }

    /// The files that may hold the child module `name` of module `id` in `file`.
    fn child_files(
        &self,
        id: usize,
        file: &Path,
        name: &str,
        path_attr: Option<&str>,
    ) -> Vec<PathBuf> {
        match path_attr {
            Some(p) => vec![file.parent().expect("a folder").join(p)],
            None => {
                let dir = &self.modules[id].dir;
                vec![
                    dir.join(format!("{name}.rs")),
                    dir.join(name).join("mod.rs"),
                ]
            }
        }
    }

    /// The module that `path`, used in module `from`, names; `None` for another crate's.
    fn resolve(&self, from: usize, path: &[String], hops: usize) -> Option<usize> {
        let mut m = from;
        let mut i = 0;
        match path.first().map(String::as_str) {
            Some("crate") => {
                m = 0;
                i = 1;
            }
            Some("self") => i = 1,
            Some("super") => {
                while path.get(i).map(String::as_str) == Some("super") {
                    m = self.modules[m].parent?;
                    i += 1;
                }
            }
            Some(first) => {
                m = *self.modules[from].children.get(first)?;
                i = 1;
            }
            None => return None,
        }
        while let Some(&c) = path.get(i).and_then(|s| self.modules[m].children.get(s)) {
            m = c;
            i += 1;
        }
        match path.get(i) {
            Some(name) if name != "*" && name != "self" => {
                Some(self.definer(m, name, hops).unwrap_or(m))
            }
            _ => Some(m),
        }
    }

    /// The module that defines `name`, which module `m` has or re-exports.
    fn definer(&self, m: usize, name: &str, hops: usize) -> Option<usize> {
        if hops > 16 {
            return None;
        }
        let module = &self.modules[m];
        if module.items.contains(name) {
            return Some(m);
        }
        if let Some(path) = module.reexports.get(name) {
            return self.resolve(m, path, hops + 1);
        }
        module.globs.iter().find_map(|g| {
            let target = self.resolve(m, g, hops + 1)?;
            (target != m).then_some(())?;
            self.definer(target, name, hops + 1)
        })
    }

    /// The edges between the nodes `node` maps modules to, each with where it comes from.
    fn graph(
        &self,
        node: impl Fn(&Module) -> String,
    ) -> BTreeMap<String, BTreeMap<String, String>> {
        let mut g: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
        for (id, m) in self.modules.iter().enumerate() {
            let a = node(m);
            g.entry(a.clone()).or_default();
            for (path, line) in &m.uses {
                let Some(t) = self.resolve(id, path, 0) else {
                    continue;
                };
                let b = node(&self.modules[t]);
                if a != b {
                    g.entry(a.clone()).or_default().entry(b).or_insert_with(|| {
                        format!("{}:{line} `{}`", m.file.display(), path.join("::"))
                    });
                }
            }
        }
        g
    }
}

/// The index of the bracket that closes the one at `open`.
fn matching(toks: &[(Tok, usize)], open: usize) -> usize {
    let mut depth = 0;
    for (k, (t, _)) in toks.iter().enumerate().skip(open) {
        match t {
            Tok::Punct('(' | '[' | '{') => depth += 1,
            Tok::Punct(')' | ']' | '}') => {
                depth -= 1;
                if depth == 0 {
                    return k;
                }
            }
            _ => {}
        }
    }
    toks.len().saturating_sub(1)
}

/// The index after the item that starts at `i`: after its `;` or its block.
fn item_end(toks: &[(Tok, usize)], mut i: usize) -> usize {
    while i < toks.len() {
        match toks[i].0 {
            Tok::Punct(';') => return i + 1,
            Tok::Punct('{') => return matching(toks, i) + 1,
            Tok::Punct('(' | '[') => i = matching(toks, i) + 1,
            _ => i += 1,
        }
    }
    i
}

/// The paths of a use tree, each with its alias (`*` for a glob), after `prefix`.
fn use_tree(
    toks: &[(Tok, usize)],
    prefix: Vec<String>,
    out: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut path = prefix;
    let mut i = 0;
    while i < toks.len() {
        match &toks[i].0 {
            Tok::Ident(s) if s == "as" => {
                if let Some((Tok::Ident(a), _)) = toks.get(i + 1) {
                    out.push((path.clone(), Some(a.clone())));
                }
                return;
            }
            Tok::Ident(s) if s == "self" && !path.is_empty() => {}
            Tok::Ident(s) => path.push(s.clone()),
            Tok::PathSep => {}
            Tok::Punct('*') => {
                out.push((path, Some("*".into())));
                return;
            }
            Tok::Punct('{') => {
                let close = matching(toks, i);
                let mut start = i + 1;
                let mut depth = 0;
                for k in i + 1..close {
                    match toks[k].0 {
                        Tok::Punct('{') => depth += 1,
                        Tok::Punct('}') => depth -= 1,
                        Tok::Punct(',') if depth == 0 => {
                            use_tree(&toks[start..k], path.clone(), out);
                            start = k + 1;
                        }
                        _ => {}
                    }
                }
                if start < close {
                    use_tree(&toks[start..close], path.clone(), out);
                }
                return;
            }
            _ => {}
        }
        i += 1;
    }
    if !path.is_empty() {
        out.push((path, None));
    }
}

/// A shortest cycle through `start`, if there is one.
fn cycle_through(
    g: &BTreeMap<String, BTreeMap<String, String>>,
    start: &str,
) -> Option<Vec<String>> {
    let mut prev: BTreeMap<&str, &str> = BTreeMap::new();
    let mut queue = VecDeque::from([start]);
    while let Some(a) = queue.pop_front() {
        for b in g.get(a).into_iter().flat_map(|e| e.keys()) {
            if b == start {
                let mut cycle = vec![a.to_string()];
                let mut k = a;
                while k != start {
                    k = prev[k];
                    cycle.push(k.to_string());
                }
                cycle.reverse();
                cycle.push(start.to_string());
                return Some(cycle);
            }
            if !prev.contains_key(b.as_str()) && b != start {
                prev.insert(b, a);
                queue.push_back(b);
            }
        }
    }
    None
}

/// One line per cycle of `g`: the nodes in order and the use behind each edge. Every node on
/// a cycle is reported once, with a shortest cycle through the first of them.
fn cycles(g: &BTreeMap<String, BTreeMap<String, String>>) -> Vec<String> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for a in g.keys() {
        if seen.contains(a) {
            continue;
        }
        if let Some(c) = cycle_through(g, a) {
            let edges: Vec<String> = c
                .windows(2)
                .map(|w| format!("    {} -> {}: {}", w[0], w[1], g[&w[0]][&w[1]]))
                .collect();
            out.push(format!("{}\n{}", c.join(" -> "), edges.join("\n")));
            seen.extend(c);
        }
    }
    out
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The crates of the folder `src`: the library, the binary and each `src/bin` root.
fn crates_of(label: &str, src: &Path) -> Vec<Crate> {
    let mut roots = Vec::new();
    for f in ["lib.rs", "main.rs"] {
        if src.join(f).is_file() {
            roots.push(src.join(f));
        }
    }
    if let Ok(entries) = fs::read_dir(src.join("bin")) {
        let mut bins: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        bins.sort();
        for b in bins {
            if b.extension().is_some_and(|x| x == "rs") {
                roots.push(b);
            } else if b.join("main.rs").is_file() {
                roots.push(b.join("main.rs"));
            }
        }
    }
    roots
        .iter()
        .map(|r| {
            let rel = r.strip_prefix(src).unwrap_or(r);
            Crate::load(format!("{label} ({})", rel.display()), r)
        })
        .collect()
}

/// The workspace's members (from its Cargo.toml) and the firmware, each as `src` folders.
fn workspace_sources(root: &Path) -> Vec<(String, PathBuf)> {
    let manifest = fs::read_to_string(root.join("Cargo.toml")).expect("the workspace manifest");
    let start = manifest.find("\nmembers").expect("a members list");
    let list = &manifest[start..];
    let list = &list[list.find('[').expect("[") + 1..list.find(']').expect("]")];
    let mut out: Vec<(String, PathBuf)> = list
        .split(',')
        .map(|s| s.trim().trim_matches('"'))
        .filter(|s| !s.is_empty())
        .map(|m| (m.to_string(), root.join(m).join("src")))
        .collect();
    out.push(("firmware".into(), root.join("firmware/src")));
    out
}

/// The workspace's root folder.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the workspace")
}

/// The file of a module, relative to `src`.
fn file_node(src: &Path) -> impl Fn(&Module) -> String + '_ {
    move |m| {
        m.file
            .strip_prefix(src)
            .unwrap_or(&m.file)
            .display()
            .to_string()
    }
}

/// The top-level module of a module (`crate` for the root).
fn top_node(m: &Module) -> String {
    m.path.first().cloned().unwrap_or_else(|| "crate".into())
}

/// The cycles of every crate in `sources` at both granularities, and the problems met.
fn check(sources: &[(String, PathBuf)]) -> (Vec<String>, Vec<String>, usize) {
    let (mut found, mut problems, mut modules) = (Vec::new(), Vec::new(), 0);
    for (label, src) in sources {
        let crates = crates_of(label, src);
        assert!(
            !crates.is_empty(),
            "{label}: no crate root in {}",
            src.display()
        );
        let mut files = Vec::new();
        rust_files(src, &mut files);
        for f in files {
            if !crates
                .iter()
                .any(|c| c.files.contains(&f) || c.test_files.contains(&f))
            {
                problems.push(format!("{}: a file that no `mod` declares", f.display()));
            }
        }
        for c in &crates {
            modules += c.modules.len();
            problems.extend(c.problems.iter().map(|p| format!("{}: {p}", c.name)));
            for cycle in cycles(&c.graph(file_node(src))) {
                found.push(format!("{}, files: {cycle}", c.name));
            }
            for cycle in cycles(&c.graph(top_node)) {
                found.push(format!("{}, top-level modules: {cycle}", c.name));
            }
        }
    }
    (found, problems, modules)
}

#[test]
fn no_crate_of_the_workspace_has_a_module_circle() {
    let root = workspace_root();
    let sources = workspace_sources(&root);
    assert!(sources.len() > 5, "the workspace's members: {sources:?}");
    let (found, problems, modules) = check(&sources);
    println!("{} crates' sources, {modules} modules", sources.len());
    assert!(
        problems.is_empty(),
        "the module tree is incomplete:\n{}",
        problems.join("\n")
    );
    assert!(found.is_empty(), "module circles:\n{}", found.join("\n"));
}

/// The checker on a small crate with known edges: `a` and `b::c` form a circle through a
/// re-export (`crate::B` is `b::c`'s) and `super::`; without the back edge there is none.
#[test]
fn the_checker_finds_a_circle_through_re_exports_super_and_folders() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let src = dir.path().join("src");
    fs::create_dir_all(src.join("b")).expect("folders");
    let write = |p: &str, s: &str| fs::write(src.join(p), s).expect("a file");
    write("lib.rs", "mod a;\nmod b;\npub use b::c::B;\n");
    write(
        "b/mod.rs",
        "pub mod c;\n#[cfg(test)]\nmod tests { use crate::a::A; }\n",
    );
    write(
        "b/c.rs",
        "//! `crate::a::A` in a comment is no use.\npub struct B;\n",
    );
    write(
        "a.rs",
        "mod d { pub fn f() {} }\npub struct A(crate::B);\nfn g() { d::f() }\n",
    );
    let sources = [("toy".to_string(), src.clone())];
    let (found, problems, modules) = check(&sources);
    assert!(problems.is_empty(), "{problems:?}");
    assert_eq!(modules, 5);
    assert!(found.is_empty(), "{found:?}");
    write(
        "b/c.rs",
        "pub struct B;\nfn g() -> usize { std::mem::size_of::<super::super::a::A>() }\n",
    );
    let (found, _, _) = check(&sources);
    assert_eq!(found.len(), 2, "{found:#?}");
    assert!(
        found[0].contains("files: a.rs -> b/c.rs -> a.rs"),
        "{}",
        found[0]
    );
    assert!(
        found[1].contains("top-level modules: a -> b -> a"),
        "{}",
        found[1]
    );
    write("b/orphan.rs", "pub struct C;\n");
    let (_, problems, _) = check(&sources);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].ends_with("orphan.rs: a file that no `mod` declares"),
        "{problems:?}"
    );
}
