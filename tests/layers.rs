//! The shape of `env/src` that ARCHITECTURE.md promises: its folders are layers, each importing
//! only those below it; no file reaches, through the files it imports, one that imports it; and
//! no folder holds more than a quarter of the crate's lines.
//!
//! The graph is read from the source: `use` trees and `crate::`/`super::`/`self::` paths, and a
//! parent's `child::` paths into the modules it declares. A name re-exported by a `mod.rs`
//! resolves to the file that defines it, so a folder's re-exports join nothing. Test modules
//! and test-only files are left out: a test may import what it checks.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// One source file as a module: its path from the crate root and its code without comments
/// and test modules.
struct Module {
    path: Vec<String>,
    code: String,
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../env/src")
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn module_path(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src()).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    match last.as_str() {
        "lib.rs" | "mod.rs" => {}
        name => parts.push(name.trim_end_matches(".rs").to_owned()),
    }
    parts
}

/// The code without `//` comments (doc comments name paths too) and without the blocks under
/// `#[cfg(test)]`.
fn strip(text: &str) -> String {
    let mut code = String::new();
    for line in text.lines() {
        let cut = line
            .match_indices("//")
            .find(|(i, _)| *i == 0 || line.as_bytes()[i - 1] != b':')
            .map_or(line.len(), |(i, _)| i);
        code.push_str(&line[..cut]);
        code.push('\n');
    }
    while let Some(at) = code.find("#[cfg(test)]") {
        let rest = &code[at..];
        let end = match (rest.find('{'), rest.find(';')) {
            (Some(open), semi) if semi.is_none_or(|s| open < s) => {
                let mut depth = 0;
                let mut end = rest.len();
                for (i, c) in rest.char_indices().skip(open) {
                    depth += match c {
                        '{' => 1,
                        '}' => -1,
                        _ => 0,
                    };
                    if depth == 0 {
                        end = i + 1;
                        break;
                    }
                }
                end
            }
            (_, Some(semi)) => semi + 1,
            _ => rest.len(),
        };
        code.replace_range(at..at + end, "");
    }
    code
}

/// The modules declared `#[cfg(test)] mod name;`: test-only files.
fn test_only(text: &str) -> Vec<String> {
    let lines: Vec<&str> = text.lines().map(str::trim).collect();
    lines
        .windows(2)
        .filter(|w| w[0] == "#[cfg(test)]")
        .filter_map(|w| {
            let decl = w[1].trim_start_matches("pub(crate) ").trim_start_matches("pub ");
            decl.strip_prefix("mod ")?.strip_suffix(';').map(str::to_owned)
        })
        .collect()
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Every path a `use` tree names, with braces and `self` expanded; a renamed one as
/// `path#alias`.
fn expand(tree: &str) -> Vec<String> {
    let tree: String = tree
        .replace(" as ", "#")
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect();
    let mut out = Vec::new();
    expand_into("", &tree, &mut out);
    out
}

fn expand_into(prefix: &str, tree: &str, out: &mut Vec<String>) {
    let Some(open) = tree.find('{') else {
        let full = match tree {
            "self" => prefix.trim_end_matches("::").to_owned(),
            _ => format!("{prefix}{tree}"),
        };
        out.push(full);
        return;
    };
    let head = format!("{prefix}{}", &tree[..open]);
    let inner = &tree[open + 1..tree.rfind('}').unwrap()];
    let mut depth = 0;
    let mut start = 0;
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                if i > start {
                    expand_into(&head, &inner[start..i], out);
                }
                start = i + 1;
            }
            _ => {}
        }
    }
    if inner.len() > start {
        expand_into(&head, &inner[start..], out);
    }
}

/// The `use` statements of some code: (whether it re-exports, its tree), without the
/// statement's own text left in the code it returns.
fn uses(code: &str) -> (Vec<(bool, String)>, String) {
    let mut found = Vec::new();
    let mut rest = String::new();
    let mut chars = code;
    while let Some(at) = chars.find("use ") {
        let before = &chars[..at];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let lead = before[line_start..].trim();
        let is_use = lead.is_empty() || lead.starts_with("pub");
        let boundary = at == 0 || !is_ident(chars[..at].chars().last().unwrap());
        if !(is_use && boundary) {
            rest.push_str(&chars[..at + 4]);
            chars = &chars[at + 4..];
            continue;
        }
        let end = chars[at..].find(';').map_or(chars.len(), |e| at + e);
        rest.push_str(&chars[..line_start]);
        found.push((lead.starts_with("pub"), chars[at + 4..end].trim().to_owned()));
        chars = &chars[(end + 1).min(chars.len())..];
    }
    rest.push_str(chars);
    (found, rest)
}

/// The paths written inline that start at `heads` (`crate`, `super`, `self` or a child module).
fn inline_paths(code: &str, heads: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for head in heads {
        let needle = format!("{head}::");
        for (at, _) in code.match_indices(&needle) {
            let before = code[..at].chars().last();
            if before.is_some_and(|c| is_ident(c) || c == ':') {
                continue;
            }
            let tail: String = code[at..].chars().take_while(|&c| is_ident(c) || c == ':').collect();
            out.push(tail.trim_end_matches(':').to_owned());
        }
    }
    out
}

struct Crate {
    modules: BTreeMap<Vec<String>, Module>,
}

impl Crate {
    fn read() -> Self {
        let mut all = Vec::new();
        files(&src(), &mut all);
        let mut modules = BTreeMap::new();
        let mut excluded = BTreeSet::new();
        for file in &all {
            let text = fs::read_to_string(file).unwrap();
            let path = module_path(file);
            for name in test_only(&text) {
                let mut child = path.clone();
                child.push(name);
                excluded.insert(child);
            }
            modules.insert(
                path.clone(),
                Module {
                    path,
                    code: strip(&text),
                },
            );
        }
        modules.retain(|p, _| !excluded.contains(p));
        Self { modules }
    }

    /// The children a module declares with `mod name;`.
    fn children(&self, m: &Module) -> Vec<String> {
        self.modules
            .keys()
            .filter(|p| p.len() == m.path.len() + 1 && p.starts_with(&m.path))
            .map(|p| p.last().unwrap().clone())
            .collect()
    }

    /// A path written in module `from`, made absolute.
    fn absolute(&self, from: &[String], path: &str) -> Option<Vec<String>> {
        let mut segs = path.split("::").filter(|s| !s.is_empty());
        let mut abs: Vec<String> = match segs.next()? {
            "crate" => Vec::new(),
            "self" => from.to_vec(),
            "super" => from[..from.len().checked_sub(1)?].to_vec(),
            child => {
                let mut p = from.to_vec();
                p.push(child.to_owned());
                if !self.modules.contains_key(&p) {
                    return None;
                }
                p
            }
        };
        for s in segs {
            match s {
                "super" => {
                    abs.pop()?;
                }
                _ => abs.push(s.to_owned()),
            }
        }
        Some(abs)
    }

    /// The file that defines what an absolute path names: the deepest module on it, or, where
    /// that module only re-exports the name, the file it comes from.
    fn resolve(&self, abs: &[String], depth: usize) -> Option<Vec<String>> {
        let n = (0..=abs.len()).rev().find(|&n| self.modules.contains_key(&abs[..n]))?;
        let module = &self.modules[&abs[..n]];
        if n == abs.len() || depth > 8 {
            return Some(module.path.clone());
        }
        let name = &abs[n];
        let (found, _) = uses(&module.code);
        for (_, tree) in found.iter().filter(|(public, _)| *public) {
            for renamed in expand(tree) {
                let (path, alias) = renamed.split_once('#').unwrap_or((&renamed, ""));
                let seen = if alias.is_empty() {
                    path.rsplit("::").next()
                } else {
                    Some(alias)
                };
                if seen == Some(name.as_str())
                    && let Some(target) = self.absolute(&module.path, path)
                {
                    return self.resolve(&target, depth + 1);
                }
            }
        }
        Some(module.path.clone())
    }

    /// Each file and the files it imports.
    fn graph(&self) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
        let mut graph = BTreeMap::new();
        for m in self.modules.values() {
            let (found, rest) = uses(&m.code);
            let mut heads: Vec<String> = vec!["crate".into(), "super".into(), "self".into()];
            heads.extend(self.children(m));
            let mut paths: Vec<String> = found
                .iter()
                .filter(|(public, _)| !public)
                .flat_map(|(_, tree)| expand(tree))
                .map(|p| p.split('#').next().unwrap_or(&p).to_owned())
                .collect();
            paths.extend(inline_paths(&rest, &heads));
            let edges: BTreeSet<Vec<String>> = paths
                .iter()
                .filter_map(|p| self.absolute(&m.path, p))
                .filter_map(|abs| self.resolve(&abs, 0))
                .filter(|to| *to != m.path && !to.is_empty())
                .collect();
            graph.insert(m.path.clone(), edges);
        }
        graph
    }
}

fn name(path: &[String]) -> String {
    if path.is_empty() { "lib".into() } else { path.join("/") }
}

/// A cycle through `graph`, as the files on it, if there is one.
fn cycle(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    fn visit(
        node: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<String>> {
        state.insert(node.clone(), 1);
        stack.push(node.clone());
        for next in graph.get(node).into_iter().flatten() {
            match state.get(next) {
                Some(1) => {
                    let from = stack.iter().position(|n| n == next).unwrap();
                    let mut names: Vec<String> = stack[from..].iter().map(|n| name(n)).collect();
                    names.push(name(next));
                    return Some(names);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(next, graph, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(node.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        if !state.contains_key(node)
            && let Some(c) = visit(node, graph, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

#[test]
fn no_file_of_env_reaches_through_its_imports_a_file_that_imports_it() {
    let krate = Crate::read();
    let graph = krate.graph();
    // The reader sees real edges: the episode loop is imported by the code that runs episodes.
    let edge = |from: &str, to: &str| {
        let key = |s: &str| s.split('/').map(str::to_owned).collect::<Vec<_>>();
        graph.get(&key(from)).is_some_and(|e| e.contains(&key(to)))
    };
    assert!(
        edge("eval/runner", "control/run"),
        "the graph misses eval/runner -> control/run"
    );
    assert!(
        edge("episode/env", "scenario/spec"),
        "the graph misses episode/env -> scenario/spec"
    );
    if let Some(c) = cycle(&graph) {
        panic!("an import cycle among env/src's files: {}", c.join(" -> "));
    }
}

/// The folders of env/src, lowest first: each may import only those before it. ARCHITECTURE.md
/// lists them in this order.
const LAYERS: [&str; 11] = [
    "geometry", "object", "camera", "features", "law", "plant", "scenario", "episode", "control", "vector", "eval",
];

#[test]
fn each_folder_of_env_imports_only_the_layers_below_it() {
    let graph = Crate::read().graph();
    let layer = |path: &[String]| path.first().and_then(|top| LAYERS.iter().position(|l| l == top));
    let mut wrong = Vec::new();
    for (from, edges) in &graph {
        if from.is_empty() {
            continue;
        }
        let Some(at) = layer(from) else {
            panic!(
                "env/src/{}/ is not among the layers; place it in LAYERS and ARCHITECTURE.md",
                from[0]
            );
        };
        for to in edges {
            if layer(to).is_some_and(|l| l > at) {
                wrong.push(format!("{} -> {}", name(from), name(to)));
            }
        }
    }
    assert!(wrong.is_empty(), "imports of a higher layer: {wrong:?}");
}

#[test]
fn no_folder_of_env_holds_more_than_a_quarter_of_its_lines() {
    let mut all = Vec::new();
    files(&src(), &mut all);
    let mut by_folder: BTreeMap<String, usize> = BTreeMap::new();
    let mut total = 0;
    for f in &all {
        let lines = fs::read_to_string(f).unwrap().lines().count();
        total += lines;
        let rel = f.strip_prefix(src()).unwrap();
        if rel.components().count() > 1 {
            let top = rel.iter().next().unwrap().to_string_lossy().into_owned();
            *by_folder.entry(top).or_default() += lines;
        }
    }
    for (folder, lines) in &by_folder {
        assert!(
            *lines * 4 <= total,
            "env/src/{folder}/ holds {lines} of the crate's {total} lines, over a quarter"
        );
    }
}
