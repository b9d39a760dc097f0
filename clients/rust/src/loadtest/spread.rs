//! Which server URL each socket connects to, when the test is given several (the nodes of a
//! cluster, where a room made on one node exists on all).
//!
//! In room `r`, the sockets are counted participants first, then viewers: participant `i` is
//! socket `i`, viewer `j` socket `participants_per_room + j`. A role's socket `k` goes to entry
//! `(r + k) mod m` of that role's list of URL indices (`m` entries; by default every URL in order).
//! So by default each meeting is spread over every node, and so are one room's viewers; the rooms'
//! starting nodes rotate, so that rooms of one participant spread their publishers too; and a
//! room's viewers continue the count after its participants, so that a room of one participant and
//! one viewer on two nodes has them on different nodes.
//!
//! The syntax (`--spread`): `round-robin` (the default), or `ROLE=NODES[,ROLE=NODES]` where `ROLE`
//! is `participants` or `viewers` and `NODES` is `all` or URL indices joined by `+` (`0` is the
//! first URL; an index may repeat, to give it a larger share). A role not named is `all`.

use std::fmt;
use std::str::FromStr;

/// Where a role's sockets go.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum Nodes {
    /// Round-robin over every URL.
    #[default]
    All,
    /// Round-robin over these URL indices (not empty).
    Only(Vec<usize>),
}

impl Nodes {
    /// Entry `k` of the round-robin over `nodes` URLs.
    fn pick(&self, k: usize, nodes: usize) -> usize {
        match self {
            Nodes::All => k % nodes.max(1),
            Nodes::Only(list) => list[k % list.len()],
        }
    }
}

impl fmt::Display for Nodes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Nodes::All => f.write_str("all"),
            Nodes::Only(list) => {
                let list: Vec<String> = list.iter().map(usize::to_string).collect();
                f.write_str(&list.join("+"))
            }
        }
    }
}

/// How participants and viewers are spread over the URLs (see the module).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Spread {
    /// Where participants go.
    pub participants: Nodes,
    /// Where viewers go.
    pub viewers: Nodes,
}

/// Why a `--spread` does not parse, or does not fit the URLs given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpreadError(String);

impl fmt::Display for SpreadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SpreadError {}

const SYNTAX: &str = "round-robin, or ROLE=NODES[,ROLE=NODES] with ROLE participants or viewers and NODES all \
                      or URL indices joined by + (0 is the first --url), e.g. participants=0,viewers=1";

impl FromStr for Spread {
    type Err = SpreadError;

    fn from_str(text: &str) -> Result<Spread, SpreadError> {
        let text = text.trim();
        if text == "round-robin" {
            return Ok(Spread::default());
        }
        if text.is_empty() {
            return Err(SpreadError(format!("expected {SYNTAX}; found nothing")));
        }
        let mut spread = Spread::default();
        let (mut participants, mut viewers) = (false, false);
        for part in text.split(',').map(str::trim) {
            let Some((role, nodes)) = part.split_once('=') else {
                return Err(SpreadError(format!("'{part}' has no '=': expected {SYNTAX}")));
            };
            let (role, nodes) = (role.trim(), nodes.trim());
            let (slot, seen) = match role {
                "participants" => (&mut spread.participants, &mut participants),
                "viewers" => (&mut spread.viewers, &mut viewers),
                _ => {
                    return Err(SpreadError(format!(
                        "unknown role '{role}' in '{part}': expected participants or viewers"
                    )));
                }
            };
            if std::mem::replace(seen, true) {
                return Err(SpreadError(format!("{role} is given twice")));
            }
            *slot = parse_nodes(nodes).map_err(|why| SpreadError(format!("{role}={nodes}: {why}")))?;
        }
        Ok(spread)
    }
}

fn parse_nodes(text: &str) -> Result<Nodes, String> {
    if text == "all" {
        return Ok(Nodes::All);
    }
    let expected = "expected all or URL indices joined by + (0 is the first --url), e.g. 0 or 1+2";
    if text.is_empty() {
        return Err(format!("{expected}; found nothing"));
    }
    text.split('+')
        .map(|index| index.trim().parse::<usize>().map_err(|_| format!("{expected}; found '{index}'")))
        .collect::<Result<Vec<_>, _>>()
        .map(Nodes::Only)
}

impl fmt::Display for Spread {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == Spread::default() {
            f.write_str("round-robin")
        } else {
            write!(f, "participants={},viewers={}", self.participants, self.viewers)
        }
    }
}

impl Spread {
    /// Refuses a URL index beyond the `nodes` URLs given.
    pub fn check(&self, nodes: usize) -> Result<(), SpreadError> {
        for (role, list) in [("participants", &self.participants), ("viewers", &self.viewers)] {
            if let Nodes::Only(list) = list
                && let Some(bad) = list.iter().find(|&&i| i >= nodes)
            {
                let have = match nodes {
                    1 => "1 --url is given, index 0".to_owned(),
                    n => format!("{n} --url are given, indices 0 to {}", n - 1),
                };
                return Err(SpreadError(format!(
                    "{role}={list}: there is no URL index {bad} ({have})",
                    list = Nodes::Only(list.clone())
                )));
            }
        }
        Ok(())
    }

    /// The URL index for participant `index` of room `room`, of `nodes` URLs.
    pub fn participant(&self, room: usize, index: usize, nodes: usize) -> usize {
        self.participants.pick(room + index, nodes)
    }

    /// The URL index for viewer `index` of room `room` (which has `participants` participants), of
    /// `nodes` URLs.
    pub fn viewer(&self, room: usize, participants: usize, index: usize, nodes: usize) -> usize {
        self.viewers.pick(room + participants + index, nodes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Spread, String> {
        text.parse::<Spread>().map_err(|e| e.to_string())
    }

    /// How many of each role's sockets land on each node.
    fn counts(spread: &Spread, rooms: usize, participants: usize, viewers: usize, nodes: usize) -> Vec<(usize, usize)> {
        let mut counts = vec![(0, 0); nodes];
        for r in 0..rooms {
            (0..participants).for_each(|i| counts[spread.participant(r, i, nodes)].0 += 1);
            (0..viewers).for_each(|j| counts[spread.viewer(r, participants, j, nodes)].1 += 1);
        }
        counts
    }

    #[test]
    fn round_robin_spreads_each_meeting_over_every_node() {
        let spread = Spread::default();
        // 100 meetings × 6 over 3 nodes: every meeting has two participants on each node.
        for r in 0..100 {
            let mut per_node = [0; 3];
            (0..6).for_each(|i| per_node[spread.participant(r, i, 3)] += 1);
            assert_eq!(per_node, [2, 2, 2], "room {r}");
        }
        // Room r starts at node r mod n: participant i of room r is on (r + i) mod n.
        assert_eq!((0..4).map(|i| spread.participant(1, i, 3)).collect::<Vec<_>>(), [1, 2, 0, 1]);
        // Viewers continue the room's count after its participants.
        assert_eq!((0..3).map(|j| spread.viewer(0, 2, j, 3)).collect::<Vec<_>>(), [2, 0, 1]);
        // 1 room × 2000 viewers over 2 nodes: the publisher on node 0, 1000 viewers on each.
        assert_eq!(counts(&spread, 1, 1, 2000, 2), [(1, 1000), (0, 1000)]);
        // A room of one participant and one viewer has them apart; the rooms alternate.
        assert_eq!(counts(&spread, 4, 1, 1, 2), [(2, 2), (2, 2)]);
        assert_ne!(spread.participant(0, 0, 2), spread.viewer(0, 1, 0, 2));
        // One URL: everything on it.
        assert_eq!(counts(&spread, 3, 4, 5, 1), [(12, 15)]);
    }

    #[test]
    fn named_nodes_take_their_role() {
        let spread = parse("participants=0,viewers=1").unwrap();
        assert_eq!(counts(&spread, 2, 3, 4, 2), [(6, 0), (0, 8)]);
        // The publisher on node 0, its 2000 viewers over every node.
        assert_eq!(counts(&parse("participants=0").unwrap(), 1, 1, 2000, 2), [(1, 1000), (0, 1000)]);
        // Viewers on nodes 1 and 2 only, alternately; participants round-robin over all three.
        let spread = parse("viewers=1+2").unwrap();
        assert_eq!(counts(&spread, 1, 3, 10, 3), [(1, 0), (1, 5), (1, 5)]);
        // A repeated index is a larger share.
        assert_eq!(counts(&parse("viewers=0+1+1").unwrap(), 1, 1, 9, 2), [(1, 3), (0, 6)]);
    }

    #[test]
    fn the_syntax() {
        assert_eq!(parse("round-robin"), Ok(Spread::default()));
        assert_eq!(parse(" participants = all , viewers=all "), Ok(Spread::default()));
        assert_eq!(
            parse("viewers=1,participants=0"),
            Ok(Spread { participants: Nodes::Only(vec![0]), viewers: Nodes::Only(vec![1]) })
        );
        assert_eq!(parse("viewers=2+0"), Ok(Spread { participants: Nodes::All, viewers: Nodes::Only(vec![2, 0]) }));
        assert_eq!(Spread::default().to_string(), "round-robin");
        assert_eq!(parse("viewers=2+0").unwrap().to_string(), "participants=all,viewers=2+0");
    }

    #[test]
    fn errors_say_what_was_expected() {
        let syntax = "round-robin, or ROLE=NODES[,ROLE=NODES] with ROLE participants or viewers and NODES all or URL \
                      indices joined by + (0 is the first --url), e.g. participants=0,viewers=1";
        assert_eq!(parse(""), Err(format!("expected {syntax}; found nothing")));
        assert_eq!(parse("round-robin,viewers=1"), Err(format!("'round-robin' has no '=': expected {syntax}")));
        assert_eq!(parse("participants"), Err(format!("'participants' has no '=': expected {syntax}")));
        assert_eq!(
            parse("viewer=1"),
            Err("unknown role 'viewer' in 'viewer=1': expected participants or viewers".into())
        );
        assert_eq!(parse("viewers=1,viewers=0"), Err("viewers is given twice".into()));
        let nodes = "expected all or URL indices joined by + (0 is the first --url), e.g. 0 or 1+2";
        assert_eq!(parse("viewers=a"), Err(format!("viewers=a: {nodes}; found 'a'")));
        assert_eq!(parse("participants=0+"), Err(format!("participants=0+: {nodes}; found ''")));
        assert_eq!(parse("participants=-1"), Err(format!("participants=-1: {nodes}; found '-1'")));
        assert_eq!(parse("viewers="), Err(format!("viewers=: {nodes}; found nothing")));
    }

    #[test]
    fn indices_must_name_a_url() {
        let spread = parse("participants=0,viewers=1+2").unwrap();
        assert_eq!(spread.check(3), Ok(()));
        assert_eq!(
            spread.check(2).unwrap_err().to_string(),
            "viewers=1+2: there is no URL index 2 (2 --url are given, indices 0 to 1)"
        );
        assert_eq!(
            parse("participants=1").unwrap().check(1).unwrap_err().to_string(),
            "participants=1: there is no URL index 1 (1 --url is given, index 0)"
        );
        assert_eq!(Spread::default().check(1), Ok(()));
    }
}
