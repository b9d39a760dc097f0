//! The registry of rooms: creating them (with their tokens), finding them by name, listing the
//! public ones.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::auth::{RandomError, Token};
use crate::config::Limits;
use crate::metrics::Metrics;
use crate::room::{Room, RoomSummary};
use facecast_protocol::{CLOSE_GOING_AWAY, REASON_ROOM_CLOSED};

use facecast_protocol::{MAX_NAME_BYTES as MAX_NAME_LEN, is_valid_name};

/// Why a room could not be created.
#[derive(Debug)]
pub enum CreateError {
    /// The name breaks the rules of [`is_valid_name`].
    BadName(String),
    /// A room of that name exists.
    Exists(String),
    /// `max_rooms` rooms exist.
    TooMany(usize),
    /// No token could be made.
    Random(RandomError),
    /// A clustered node could not reach the cluster's bucket (NATS).
    Unavailable(String),
}

impl fmt::Display for CreateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CreateError::BadName(n) => {
                write!(f, "room name '{n}': expected 1 to {MAX_NAME_LEN} ASCII letters, digits, '-', '_' or '.'")
            }
            CreateError::Exists(n) => write!(f, "room {n} exists already"),
            CreateError::TooMany(limit) => write!(f, "the server holds its most rooms ({limit})"),
            CreateError::Random(e) => write!(f, "{e}"),
            CreateError::Unavailable(why) => write!(f, "the cluster cannot be reached ({why}); try again later"),
        }
    }
}

impl std::error::Error for CreateError {}

/// A new room and the secrets that only its creator is told.
#[derive(Debug)]
pub struct CreatedRoom {
    /// The room.
    pub room: Arc<Room>,
    /// The token participants join with.
    pub token: Token,
    /// For a private room: the token viewers need.
    pub view_token: Option<Token>,
}

/// All rooms.
#[derive(Debug)]
pub struct Rooms {
    rooms: Mutex<BTreeMap<String, Arc<Room>>>,
    limits: Arc<Limits>,
    metrics: Arc<Metrics>,
}

impl Rooms {
    /// No rooms yet.
    pub fn new(limits: Arc<Limits>, metrics: Arc<Metrics>) -> Self {
        Rooms { rooms: Mutex::new(BTreeMap::new()), limits, metrics }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<String, Arc<Room>>> {
        self.rooms.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Creates a room; `name` `None` picks a random one. `private` makes viewers need a token.
    pub fn create(&self, name: Option<&str>, private: bool) -> Result<CreatedRoom, CreateError> {
        let name = match name {
            Some(n) => n.to_owned(),
            None => format!("room-{}", &Token::random().map_err(CreateError::Random)?.expose()[..10]),
        };
        let token = Token::random().map_err(CreateError::Random)?;
        let view_token = if private { Some(Token::random().map_err(CreateError::Random)?) } else { None };
        self.add(&name, token, view_token, true)
    }

    /// Creates a room with tokens the caller chose (the demo room, tests); it does not expire.
    pub fn insert(&self, name: &str, token: Token, view_token: Option<Token>) -> Result<CreatedRoom, CreateError> {
        self.add(name, token, view_token, false)
    }

    fn add(
        &self,
        name: &str,
        token: Token,
        view_token: Option<Token>,
        expires: bool,
    ) -> Result<CreatedRoom, CreateError> {
        if !is_valid_name(name) {
            return Err(CreateError::BadName(name.to_owned()));
        }
        let room = Room::new(
            name.to_owned(),
            token.hash(),
            view_token.as_ref().map(Token::hash),
            self.limits.clone(),
            self.metrics.clone(),
        );
        let room = self.insert_room(if expires { room.expiring() } else { room })?;
        Ok(CreatedRoom { room, token, view_token })
    }

    /// Adds a room made elsewhere (a cluster's): refused if its name is taken here or
    /// `max_rooms` exist.
    pub fn insert_room(&self, room: Room) -> Result<Arc<Room>, CreateError> {
        let mut rooms = self.lock();
        if rooms.contains_key(room.name()) {
            return Err(CreateError::Exists(room.name().to_owned()));
        }
        if rooms.len() >= self.limits.max_rooms {
            return Err(CreateError::TooMany(self.limits.max_rooms));
        }
        let room = Arc::new(room);
        rooms.insert(room.name().to_owned(), room.clone());
        Ok(room)
    }

    /// Deletes the room called `name`: its sockets close with 1001 `room closed`, its replays
    /// stop. The room, if there was one.
    pub fn remove(&self, name: &str) -> Option<Arc<Room>> {
        let room = self.lock().remove(name)?;
        room.close(CLOSE_GOING_AWAY, REASON_ROOM_CLOSED);
        Some(room)
    }

    /// Deletes every expiring room that has been empty for `ttl`; their names.
    pub fn expire_idle(&self, ttl: Duration) -> Vec<String> {
        let now = std::time::Instant::now();
        let gone: Vec<Arc<Room>> = {
            let mut rooms = self.lock();
            let names: Vec<String> = rooms
                .values()
                .filter(|r| r.idle_for(now).is_some_and(|idle| idle >= ttl))
                .map(|r| r.name().to_owned())
                .collect();
            names.iter().filter_map(|n| rooms.remove(n)).collect()
        };
        gone.iter()
            .map(|room| {
                room.close(CLOSE_GOING_AWAY, "room expired");
                room.name().to_owned()
            })
            .collect()
    }

    /// The room called `name`.
    pub fn get(&self, name: &str) -> Option<Arc<Room>> {
        self.lock().get(name).cloned()
    }

    /// The public rooms, by name.
    pub fn list_public(&self) -> Vec<RoomSummary> {
        let rooms: Vec<Arc<Room>> = self.lock().values().cloned().collect();
        rooms.iter().filter(|r| !r.is_private()).map(|r| r.summary()).collect()
    }

    /// How many rooms exist.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether no room exists.
    pub fn is_empty(&self) -> bool {
        self.lock().is_empty()
    }

    /// Every room (shutdown).
    pub fn all(&self) -> Vec<Arc<Room>> {
        self.lock().values().cloned().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_tokens_and_limits() {
        let rooms = Rooms::new(Arc::new(Limits { max_rooms: 2, ..Limits::default() }), Arc::default());
        let a = rooms.create(Some("standup"), false).unwrap();
        assert!(a.room.check_join_token(Some(a.token.expose())));
        assert!(!a.room.check_join_token(Some("nope")));
        assert!(!a.room.check_join_token(None));
        assert!(matches!(rooms.create(Some("standup"), false), Err(CreateError::Exists(_))));
        assert!(matches!(rooms.create(Some("a/b"), false), Err(CreateError::BadName(_))));
        let b = rooms.create(None, true).unwrap();
        assert!(b.room.name().starts_with("room-"));
        assert!(!b.room.check_view_token(None));
        assert!(b.room.check_view_token(Some(b.view_token.as_ref().unwrap().expose())));
        assert!(matches!(rooms.create(None, false), Err(CreateError::TooMany(2))));
        let listed: Vec<String> = rooms.list_public().into_iter().map(|r| r.room).collect();
        assert_eq!(listed, ["standup"]);
    }
}
