//! The kinematic tree of a URDF: one root, every other link with exactly one parent
//! joint, no loop; and the chain from the root to the tip link.

use super::xml::{Cx, RawRobot};
use crate::spec::SpecError;
use std::collections::HashMap;

/// The most joints a chain may move (the joint counts [`crate::dispatch`] supports).
pub const MAX_CHAIN_JOINTS: usize = 12;

/// Links and joints by index, with the parent joint of each link.
pub(super) struct Tree<'r> {
    pub robot: &'r RawRobot,
    /// Link index by name.
    pub link: HashMap<&'r str, usize>,
    /// The joint whose child each link is (none for the root).
    pub parent_joint: Vec<Option<usize>>,
    /// Parent and child link of each joint.
    pub ends: Vec<(usize, usize)>,
    /// The root link.
    pub root: usize,
}

impl<'r> Tree<'r> {
    /// Check the structure and index it.
    pub fn new(cx: &Cx, robot: &'r RawRobot) -> Result<Tree<'r>, SpecError> {
        if robot.links.is_empty() {
            return Err(cx.err(0, "/robot/link", "the robot has no <link>"));
        }
        let mut link = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link.insert(l.name.as_str(), i).is_some() {
                return Err(cx.err(l.at, format!("{}/@name", l.path), format!("link `{}` is defined twice", l.name)));
            }
        }
        let mut joint = HashMap::new();
        let mut parent_joint = vec![None; robot.links.len()];
        let mut ends = Vec::with_capacity(robot.joints.len());
        for (k, j) in robot.joints.iter().enumerate() {
            if joint.insert(j.name.as_str(), k).is_some() {
                return Err(cx.err(j.at, format!("{}/@name", j.path), format!("joint `{}` is defined twice", j.name)));
            }
            let find = |name: &str, at: usize, tag: &str| {
                link.get(name).copied().ok_or_else(|| {
                    cx.err(at, format!("{}/{tag}/@link", j.path), format!("link `{name}` is not defined"))
                })
            };
            let p = find(&j.parent, j.parent_at, "parent")?;
            let c = find(&j.child, j.child_at, "child")?;
            if let Some(other) = parent_joint[c] {
                let o: &super::xml::RawJoint = &robot.joints[other];
                return Err(cx.err(
                    j.child_at,
                    format!("{}/child/@link", j.path),
                    format!("link `{}` has two parents (joints `{}` and `{}`)", j.child, o.name, j.name),
                ));
            }
            parent_joint[c] = Some(k);
            ends.push((p, c));
        }
        for j in &robot.joints {
            if let Some((m, at)) = &j.mimic
                && !joint.contains_key(m.as_str())
            {
                return Err(cx.err(*at, format!("{}/mimic/@joint", j.path), format!("joint `{m}` is not defined")));
            }
        }
        let roots: Vec<usize> = (0..robot.links.len()).filter(|&i| parent_joint[i].is_none()).collect();
        let tree = Tree { robot, link, parent_joint, ends, root: roots.first().copied().unwrap_or(0) };
        tree.check_roots(cx, &roots)?;
        tree.check_loops(cx)?;
        Ok(tree)
    }

    fn check_roots(&self, cx: &Cx, roots: &[usize]) -> Result<(), SpecError> {
        let links = &self.robot.links;
        match roots {
            [] => Err(self.loop_error(cx, 0, "every link has a parent, so none is the root")),
            [_] => Ok(()),
            [_, second, ..] => {
                let names: Vec<&str> = roots.iter().map(|&r| links[r].name.as_str()).collect();
                Err(cx.err(
                    links[*second].at,
                    links[*second].path.clone(),
                    format!(
                        "{} links have no parent ({}): a URDF is one tree with one root",
                        roots.len(),
                        names.join(", ")
                    ),
                ))
            }
        }
    }

    /// With one root and at most one parent per link, a link that does not reach the
    /// root by its parents is on a loop.
    fn check_loops(&self, cx: &Cx) -> Result<(), SpecError> {
        for start in 0..self.robot.links.len() {
            let mut l = start;
            for _ in 0..=self.robot.links.len() {
                match self.parent_joint[l] {
                    None => break,
                    Some(k) => l = self.ends[k].0,
                }
            }
            if self.parent_joint[l].is_some() {
                return Err(self.loop_error(cx, start, "its links do not reach the root"));
            }
        }
        Ok(())
    }

    /// The loop reached from link `start` by its parents, located at the joint that
    /// closes it: the parent joint of the loop's first link in the file.
    fn loop_error(&self, cx: &Cx, start: usize, why: &str) -> SpecError {
        let n = self.robot.links.len();
        let mut l = start;
        for _ in 0..n {
            l = self.parent_joint[l].map_or(l, |k| self.ends[k].0);
        }
        // `l` is on the loop now; collect it.
        let mut cycle = vec![l];
        while let Some(k) = self.parent_joint[*cycle.last().unwrap_or(&l)] {
            let p = self.ends[k].0;
            if p == l || cycle.len() > n {
                break;
            }
            cycle.push(p);
        }
        let first = cycle.iter().copied().min().unwrap_or(l);
        let k = self.parent_joint[first].unwrap_or(0);
        let j = &self.robot.joints[k];
        let mut names: Vec<&str> = cycle.iter().rev().map(|&i| self.robot.links[i].name.as_str()).collect();
        names.push(names[0]);
        cx.err(
            j.at,
            j.path.clone(),
            format!(
                "the joints form a loop ({}): {why}; joint `{}` closes it, making `{}` a child",
                names.join(" -> "),
                j.name,
                self.robot.links[first].name
            ),
        )
    }

    /// The joints from the root to `link`, root first.
    pub fn path_to(&self, link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut l = link;
        while let Some(k) = self.parent_joint[l] {
            path.push(k);
            l = self.ends[k].0;
        }
        path.reverse();
        path
    }

    /// Movable joints on the root-to-`link` path, and whether one of them is a mimic.
    fn movable_on_path(&self, link: usize) -> (usize, bool) {
        let path = self.path_to(link);
        let movable = path.iter().filter(|&&k| self.robot.joints[k].ty.is_movable());
        let mimic = path.iter().any(|&k| self.robot.joints[k].mimic.is_some());
        (movable.count(), mimic)
    }

    /// The tip link: `tip` when given, else the only leaf, else the leaf whose chain
    /// has the most movable joints (leaves behind a mimic joint do not count: such a
    /// chain is refused). Ambiguity is an error that lists the candidates.
    pub fn tip(&self, cx: &Cx, tip: Option<&str>) -> Result<usize, SpecError> {
        if let Some(t) = tip {
            return self.link.get(t).copied().ok_or_else(|| {
                let names: Vec<&str> = self.robot.links.iter().map(|l| l.name.as_str()).collect();
                cx.err(0, "tip", format!("the tip link `{t}` is not defined (links: {})", names.join(", ")))
            });
        }
        let has_child: Vec<bool> = {
            let mut v = vec![false; self.robot.links.len()];
            for &(p, _) in &self.ends {
                v[p] = true;
            }
            v
        };
        let leaves: Vec<usize> = (0..self.robot.links.len()).filter(|&l| !has_child[l]).collect();
        if let [only] = leaves[..] {
            return Ok(only);
        }
        let scored: Vec<(usize, usize)> = leaves
            .iter()
            .map(|&l| (l, self.movable_on_path(l)))
            .filter(|(_, (_, mimic))| !mimic)
            .map(|(l, (n, _))| (l, n))
            .collect();
        let best = scored.iter().map(|&(_, n)| n).max().unwrap_or(0);
        let top: Vec<usize> = scored.iter().filter(|&&(_, n)| n == best).map(|&(l, _)| l).collect();
        match top[..] {
            [one] => Ok(one),
            [] => Err(cx.err(0, "tip", "every leaf link hangs behind a mimic joint; name the tip with --tip LINK")),
            _ => {
                let names: Vec<String> = top.iter().map(|&l| format!("`{}`", self.robot.links[l].name)).collect();
                Err(cx.err(
                    0,
                    "tip",
                    format!(
                        "cannot choose the tip link: the leaves {} each end a chain of {best} movable joints; name one with --tip LINK (or `tip` in a scenario)",
                        names.join(", ")
                    ),
                ))
            }
        }
    }
}
