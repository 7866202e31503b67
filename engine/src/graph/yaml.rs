//! The one way flowgrasp reads YAML: saphyr's marked tree, built from the parser's events
//! through a guard that refuses what would exhaust memory or hide a mistake.
//!
//! - characters YAML does not allow (a NUL byte silently ended the text in saphyr);
//! - a text over [`MAX_YAML_BYTES`];
//! - alias expansion past [`MAX_ALIASES`] uses, [`MAX_ALIAS_NODES`] nodes or
//!   [`MAX_ALIAS_BYTES`] bytes (saphyr copies the anchored node at every alias, so a
//!   "billion laughs" text of a few hundred bytes would expand to gigabytes);
//! - nesting deeper than [`MAX_YAML_DEPTH`] (the tree is converted and dropped recursively);
//! - a key given twice in one mapping (saphyr keeps the last one silently).
//!
//! The parser is driven as an iterator, not through its recursive `load`, so that deep
//! nesting is refused here before it can overflow the stack.

use super::diag::Pos;
use super::limits::{
    MAX_ALIAS_BYTES, MAX_ALIAS_NODES, MAX_ALIASES, MAX_YAML_BYTES, MAX_YAML_DEPTH,
};
use saphyr::{MarkedYaml, Scalar, YamlLoader};
use saphyr_parser::{Event, Parser, Span, SpannedEventReceiver};
use std::collections::HashMap;
use std::fmt;

/// A problem in a YAML text, at a 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct YamlProblem {
    pub pos: Pos,
    pub message: String,
}

impl fmt::Display for YamlProblem {
    /// `LINE:COL: MESSAGE`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.pos.line, self.pos.col, self.message)
    }
}

/// The documents of a YAML text, and its duplicate keys (the tree keeps the last of each;
/// callers refuse the text but may go on to report its other problems).
pub struct Loaded<'input> {
    pub docs: Vec<MarkedYaml<'input>>,
    pub duplicates: Vec<YamlProblem>,
}

/// Parses `text` within the limits; a syntax error or a limit ends the parse.
pub fn load(text: &str) -> Result<Loaded<'_>, YamlProblem> {
    check_size(text.len() as u64)?;
    check_characters(text)?;
    let mut guard = Guard::default();
    for next in Parser::new_from_str(text) {
        let (event, span) = next.map_err(|e| YamlProblem {
            pos: Pos {
                line: e.marker().line(),
                col: e.marker().col() + 1,
            },
            message: format!("YAML syntax: {}", e.info()),
        })?;
        guard.on(event, span)?;
    }
    Ok(Loaded {
        docs: guard.loader.into_documents(),
        duplicates: guard.duplicates,
    })
}

/// Parses `text` and refuses every problem, duplicate keys included (the first one found).
pub fn load_strict(text: &str) -> Result<Vec<MarkedYaml<'_>>, YamlProblem> {
    let loaded = load(text)?;
    match loaded.duplicates.into_iter().next() {
        Some(problem) => Err(problem),
        None => Ok(loaded.docs),
    }
}

/// Reads a YAML file, refusing one over [`MAX_YAML_BYTES`] before reading it. Errors are the
/// rest of a sentence such as "cannot read the graph file: ...".
pub fn read_file(path: &std::path::Path) -> Result<String, String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let meta = file.metadata().map_err(|e| e.to_string())?;
    if meta.is_dir() {
        return Err("it is a folder".into());
    }
    if meta.len() > MAX_YAML_BYTES {
        return Err(format!(
            "it is {} bytes, over the limit of {MAX_YAML_BYTES} bytes",
            meta.len()
        ));
    }
    // The length may grow while reading (or a device reports 0): read one byte past the limit.
    let mut bytes = Vec::new();
    file.take(MAX_YAML_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > MAX_YAML_BYTES {
        return Err(format!("it is over the limit of {MAX_YAML_BYTES} bytes"));
    }
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not UTF-8 text (byte offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}

fn check_size(bytes: u64) -> Result<(), YamlProblem> {
    if bytes > MAX_YAML_BYTES {
        return Err(YamlProblem {
            pos: Pos { line: 1, col: 1 },
            message: format!(
                "the YAML text is {bytes} bytes, over the limit of {MAX_YAML_BYTES} bytes"
            ),
        });
    }
    Ok(())
}

/// Refuses the first character outside YAML's printable set (YAML 1.2, 5.1: tab, line
/// breaks, U+0020..U+007E, U+0085, U+00A0..U+D7FF, U+E000..U+FFFD, U+10000 and above).
fn check_characters(text: &str) -> Result<(), YamlProblem> {
    let printable = |c: char| {
        matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{7e}' | '\u{85}' | '\u{a0}'..='\u{d7ff}'
            | '\u{e000}'..='\u{fffd}' | '\u{10000}'..)
    };
    let Some((offset, c)) = text.char_indices().find(|&(_, c)| !printable(c)) else {
        return Ok(());
    };
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count()
        + 1;
    let name = if c == '\0' { " (NUL)" } else { "" };
    Err(YamlProblem {
        pos: Pos { line, col },
        message: format!(
            "character U+{:04X}{name} at byte offset {offset} is not allowed in YAML",
            c as u32
        ),
    })
}

/// What a node weighs once its aliases are expanded.
#[derive(Clone, Copy, Default)]
struct Weight {
    nodes: usize,
    bytes: usize,
}

/// An open list or mapping.
struct Frame {
    anchor: usize,
    weight: Weight,
    /// Keys seen so far (mappings only), by value, with their position.
    keys: Option<HashMap<String, Pos>>,
    children: usize,
}

/// A completed node as its parent sees it: its weight and, for scalars, its value as a key.
struct Child {
    weight: Weight,
    key: Option<(String, String)>,
    pos: Pos,
}

#[derive(Default)]
struct Guard<'input> {
    loader: YamlLoader<'input, MarkedYaml<'input>>,
    stack: Vec<Frame>,
    anchors: HashMap<usize, (Weight, Option<(String, String)>)>,
    aliases: usize,
    expanded: Weight,
    duplicates: Vec<YamlProblem>,
}

fn pos_of(span: &Span) -> Pos {
    Pos {
        line: span.start.line(),
        col: span.start.col() + 1,
    }
}

impl<'input> Guard<'input> {
    fn on(&mut self, event: Event<'input>, span: Span) -> Result<(), YamlProblem> {
        let pos = pos_of(&span);
        match &event {
            Event::Scalar(value, style, anchor, tag) => {
                // The key's identity is its resolved value (`1` and `"1"` differ, `a` and
                // `"a"` do not), shown as written.
                let resolved =
                    Scalar::parse_from_cow_and_metadata(value.clone(), *style, tag.as_ref())
                        .map_or_else(|| value.to_string(), |s| format!("{s:?}"));
                let key = Some((resolved, value.to_string()));
                let weight = Weight {
                    nodes: 1,
                    bytes: value.len(),
                };
                if *anchor > 0 {
                    self.anchors.insert(*anchor, (weight, key.clone()));
                }
                self.complete(Child { weight, key, pos });
            }
            Event::Alias(id) => {
                self.aliases += 1;
                let (weight, key) = self.anchors.get(id).cloned().unwrap_or_default();
                self.expanded.nodes += weight.nodes;
                self.expanded.bytes += weight.bytes;
                if self.aliases > MAX_ALIASES {
                    return Err(limit(pos, format!("more than {MAX_ALIASES} aliases")));
                }
                if self.expanded.nodes > MAX_ALIAS_NODES {
                    return Err(limit(
                        pos,
                        format!("aliases expand to more than {MAX_ALIAS_NODES} nodes"),
                    ));
                }
                if self.expanded.bytes > MAX_ALIAS_BYTES {
                    return Err(limit(
                        pos,
                        format!("aliases expand to more than {MAX_ALIAS_BYTES} bytes"),
                    ));
                }
                self.complete(Child { weight, key, pos });
            }
            Event::SequenceStart(anchor, _) | Event::MappingStart(anchor, _) => {
                if self.stack.len() >= MAX_YAML_DEPTH {
                    return Err(limit(
                        pos,
                        format!("lists and mappings nest deeper than {MAX_YAML_DEPTH} levels"),
                    ));
                }
                self.stack.push(Frame {
                    anchor: *anchor,
                    weight: Weight::default(),
                    keys: matches!(event, Event::MappingStart(..)).then(HashMap::new),
                    children: 0,
                });
            }
            Event::SequenceEnd | Event::MappingEnd => {
                if let Some(frame) = self.stack.pop() {
                    let weight = Weight {
                        nodes: frame.weight.nodes + 1,
                        bytes: frame.weight.bytes,
                    };
                    if frame.anchor > 0 {
                        self.anchors.insert(frame.anchor, (weight, None));
                    }
                    self.complete(Child {
                        weight,
                        key: None,
                        pos,
                    });
                }
            }
            _ => {}
        }
        self.loader.on_event(event, span);
        Ok(())
    }

    /// Adds a completed node to its parent; a mapping's even children are its keys.
    fn complete(&mut self, child: Child) {
        let Some(parent) = self.stack.last_mut() else {
            return;
        };
        parent.weight.nodes += child.weight.nodes;
        parent.weight.bytes += child.weight.bytes;
        let is_key = parent.children % 2 == 0;
        parent.children += 1;
        let (Some(keys), true, Some((resolved, shown))) = (&mut parent.keys, is_key, child.key)
        else {
            return;
        };
        match keys.get(&resolved) {
            Some(first) => self.duplicates.push(YamlProblem {
                pos: child.pos,
                message: format!("duplicate key '{shown}' (first at line {})", first.line),
            }),
            None => {
                keys.insert(resolved, child.pos);
            }
        }
    }
}

fn limit(pos: Pos, what: String) -> YamlProblem {
    YamlProblem {
        pos,
        message: format!("{what}: refused (see the limits in docs/graph-files.md)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(text: &str) -> String {
        match load(text) {
            Ok(_) => panic!("accepted: {text:.80}"),
            Err(problem) => problem.to_string(),
        }
    }

    /// "Billion laughs": each level lists ten aliases of the one before.
    fn laughs(levels: usize) -> String {
        let mut text = "l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n".to_owned();
        for i in 1..levels {
            let refs = vec![format!("*l{}", i - 1); 10].join(", ");
            text += &format!("l{i}: &l{i} [{refs}]\n");
        }
        text
    }

    #[test]
    fn an_alias_bomb_is_refused_at_the_alias_that_passes_the_limit() {
        // Aliases add 10 x 11 + 10 x 111 + 10 x 1111 nodes by line 4 (12 330), then 11 111 per
        // alias of line 5: the eighth (column 10 + 7 x 5) passes 100 000.
        let started = std::time::Instant::now();
        assert_eq!(
            refused(&laughs(9)),
            "5:45: aliases expand to more than 100000 nodes: refused (see the limits in docs/graph-files.md)"
        );
        assert!(
            started.elapsed().as_secs_f64() < 0.5,
            "{:?}",
            started.elapsed()
        );
        // Four levels stay within the limit and expand as written.
        let four = laughs(4);
        let loaded = load(&four).expect("12 330 nodes from aliases are allowed");
        assert_eq!(loaded.docs.len(), 1);
    }

    #[test]
    fn alias_uses_and_expanded_bytes_are_limited() {
        let many = format!("a: &a 1\nb: [{}]\n", vec!["*a"; 1001].join(", "));
        assert_eq!(
            refused(&many),
            "2:4005: more than 1000 aliases: refused (see the limits in docs/graph-files.md)"
        );
        let long = format!("a: &a {}\nb: [*a, *a]\n", "y".repeat(600_000));
        assert_eq!(
            refused(&long),
            "2:9: aliases expand to more than 1048576 bytes: refused (see the limits in docs/graph-files.md)"
        );
    }

    #[test]
    fn nesting_is_limited_without_overflowing_the_stack() {
        let deep = format!("{}{}", "[".repeat(65), "]".repeat(65));
        assert_eq!(
            refused(&deep),
            "1:65: lists and mappings nest deeper than 64 levels: refused (see the limits in docs/graph-files.md)"
        );
        let at_limit = format!("{}{}", "[".repeat(64), "]".repeat(64));
        assert!(load(&at_limit).is_ok());
        // saphyr's scanner stops unclosed flow lists at 256 levels; block nesting it leaves
        // to the loader, whose recursion overflowed the stack.
        assert_eq!(
            refused(&"[".repeat(1 << 19)),
            "1:256: YAML syntax: recursion limit exceeded"
        );
        let block: String = (0..1_000)
            .map(|i| format!("{}k:\n", " ".repeat(i)))
            .collect();
        assert_eq!(
            refused(&block),
            "65:65: lists and mappings nest deeper than 64 levels: refused (see the limits in docs/graph-files.md)"
        );
    }

    #[test]
    fn characters_outside_yaml_are_refused_where_they_are() {
        assert_eq!(
            refused("version: 1\nna\0me: x\nnodes: []\n"),
            "2:3: character U+0000 (NUL) at byte offset 13 is not allowed in YAML"
        );
        assert_eq!(
            refused("a: \"é\u{7f}\"\n"),
            "1:6: character U+007F at byte offset 6 is not allowed in YAML"
        );
        assert!(load("a: \"tab\there, é, \u{1F600}\"\r\n").is_ok());
    }

    #[test]
    fn a_text_over_the_size_limit_is_refused_before_parsing() {
        let text = "#".repeat(MAX_YAML_BYTES as usize + 1);
        assert_eq!(
            refused(&text),
            "1:1: the YAML text is 1048577 bytes, over the limit of 1048576 bytes"
        );
    }

    #[test]
    fn every_duplicate_key_is_found_with_both_lines() {
        let loaded = load(
            "nodes: []\nname: a\nx: { p: 1, \"p\": 2, '1': 3, 1: 4 }\nnodes:\n  - { id: a, id: b }\n",
        )
        .expect("parses");
        let found: Vec<String> = loaded.duplicates.iter().map(|p| p.to_string()).collect();
        assert_eq!(
            found,
            [
                "3:12: duplicate key 'p' (first at line 3)",
                "4:1: duplicate key 'nodes' (first at line 1)",
                "5:14: duplicate key 'id' (first at line 5)",
            ]
        );
        assert_eq!(
            load_strict("a: 1\nb: 2\na: 3\n").unwrap_err().to_string(),
            "3:1: duplicate key 'a' (first at line 1)"
        );
    }

    #[test]
    fn syntax_errors_name_their_position() {
        assert_eq!(
            refused("a: [1, 2\nb: 3\n"),
            "2:2: YAML syntax: illegal placement of ':' indicator"
        );
    }
}
