//! The README and the guide under docs/: every relative link names a file of the repository
//! and every `#anchor` a heading of its page (GitHub's heading ids), so no link leaves the
//! repository or points nowhere.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use pulldown_cmark::{Event, Parser, Tag, TagEnd};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The Markdown pages users read: README.md and every .md under docs/.
fn pages() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    let mut out = vec![repo().join("README.md")];
    walk(&repo().join("docs"), &mut out);
    out.sort();
    out
}

/// GitHub's id of a heading: lower case, punctuation other than `-` and `_` dropped, spaces
/// as `-`; a repeated id gets `-1`, `-2`, ...
fn heading_ids(text: &str) -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    let mut current: Option<String> = None;
    for ev in Parser::new(text) {
        match ev {
            Event::Start(Tag::Heading { .. }) => current = Some(String::new()),
            Event::Text(t) | Event::Code(t) => {
                if let Some(h) = current.as_mut() {
                    h.push_str(&t);
                }
            }
            Event::End(TagEnd::Heading(_)) => {
                let h = current.take().unwrap_or_default();
                let base: String = h
                    .to_lowercase()
                    .chars()
                    .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
                    .map(|c| if c == ' ' { '-' } else { c })
                    .collect();
                let mut id = base.clone();
                let mut k = 1;
                while ids.contains(&id) {
                    id = format!("{base}-{k}");
                    k += 1;
                }
                ids.insert(id);
            }
            _ => {}
        }
    }
    ids
}

fn links(text: &str) -> Vec<String> {
    Parser::new(text)
        .filter_map(|ev| match ev {
            Event::Start(Tag::Link { dest_url, .. } | Tag::Image { dest_url, .. }) => {
                Some(dest_url.to_string())
            }
            _ => None,
        })
        .collect()
}

#[test]
fn every_link_of_the_readme_and_the_guide_resolves_inside_the_repository() {
    let root = fs::canonicalize(repo()).unwrap();
    let mut bad = Vec::new();
    let pages = pages();
    assert!(pages.len() > 3, "{pages:?}");
    for page in &pages {
        let text = fs::read_to_string(page).unwrap();
        for link in links(&text) {
            if link.starts_with("http://")
                || link.starts_with("https://")
                || link.starts_with("mailto:")
            {
                continue;
            }
            let (path, anchor) = link.split_once('#').unwrap_or((&link, ""));
            let target = if path.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(path)
            };
            let Ok(target) = fs::canonicalize(&target) else {
                bad.push(format!("{}: {link}: no such file", page.display()));
                continue;
            };
            if !target.starts_with(&root) {
                bad.push(format!(
                    "{}: {link}: outside the repository",
                    page.display()
                ));
                continue;
            }
            if !anchor.is_empty() && target.extension().is_some_and(|x| x == "md") {
                let ids = heading_ids(&fs::read_to_string(&target).unwrap());
                if !ids.contains(anchor) {
                    bad.push(format!(
                        "{}: {link}: no heading with this id",
                        page.display()
                    ));
                }
            }
        }
    }
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

#[test]
fn the_readme_stays_a_page_for_users() {
    let text = fs::read_to_string(repo().join("README.md")).unwrap();
    let lines = text.lines().count();
    assert!(
        lines <= 300,
        "README.md has {lines} lines; the guide under docs/ holds the rest"
    );
    assert!(
        text.contains("./scripts/test"),
        "the README names the test command"
    );
}

#[test]
fn heading_ids_follow_githubs_rule() {
    let ids = heading_ids(
        "# Entropy + mean when a maximum is negative\n## `reproduce` does\n## A\n## A\n",
    );
    let want: BTreeSet<String> = [
        "entropy--mean-when-a-maximum-is-negative",
        "reproduce-does",
        "a",
        "a-1",
    ]
    .map(String::from)
    .into();
    assert_eq!(ids, want);
}
