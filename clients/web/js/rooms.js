// The room list at /: the server's public rooms (GET /api/rooms), each a link to its page,
// refreshed every few seconds; and a form for a private room and its view token.

const list = document.getElementById("rooms");
const errors = document.getElementById("errors");

function roomLink(room, token) {
  const query = token ? `?token=${encodeURIComponent(token)}` : "";
  return `/rooms/${encodeURIComponent(room)}${query}`;
}

async function refresh() {
  try {
    const response = await fetch("/api/rooms");
    if (!response.ok) throw new Error(`${response.status} ${response.statusText}`);
    const rooms = await response.json();
    list.replaceChildren(
      ...rooms.map((r) => {
        const item = document.createElement("li");
        const a = document.createElement("a");
        a.href = roomLink(r.room);
        a.textContent = r.room;
        const names = r.streams.map((s) => s.name).join(", ") || "nobody yet";
        item.append(a, ` — ${r.streams.length} face(s): ${names}; ${r.viewers} viewer(s)`);
        return item;
      }),
    );
    if (!rooms.length) list.innerHTML = "<li>no public rooms</li>";
    errors.hidden = true;
  } catch (e) {
    errors.textContent = `GET /api/rooms failed: ${e.message}`;
    errors.hidden = false;
  }
}

document.getElementById("open").addEventListener("submit", (e) => {
  e.preventDefault();
  location.href = roomLink(document.getElementById("name").value, document.getElementById("token").value);
});

refresh();
setInterval(refresh, 5000);
