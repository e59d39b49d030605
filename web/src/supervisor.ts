// The supervisor view: the live sessions, and a read-only live view of one of
// them (the same panels and 3-D arm, no controls). Works with a supervisor token from another
// machine; the live socket reconnects by itself and shows "reconnecting".
import { errorText } from "./api";
import { login, logout } from "./auth";
import { h } from "./dom";
import { LiveView } from "./liveview";
import type { Session } from "./proto";

export async function supervisorPage(root: HTMLElement): Promise<void> {
  const { api, token, me } = await login(root, "SSVEP Reach — supervisor");
  const listBox = h("div", { "data-testid": "live-sessions" });
  const liveBox = h("div", {});
  const err = h("p.error", {});
  let live: LiveView | null = null;
  const params = new URLSearchParams(location.search);

  const open = (id: number) => {
    live?.dispose();
    live = new LiveView(api, token, id, { controls: false });
    liveBox.replaceChildren(live.el);
    history.replaceState(null, "", `/supervisor?session=${id}`);
    void refresh();
  };

  const refresh = async () => {
    try {
      const [running, paused, created] = await Promise.all([
        api.sessions({ state: "running" }),
        api.sessions({ state: "paused" }),
        api.sessions({ state: "created" }),
      ]);
      const all: Session[] = [...running, ...paused, ...created].sort((a, b) => b.id - a.id);
      err.textContent = "";
      listBox.replaceChildren(
        all.length === 0
          ? h("p.muted", {}, "No live session.")
          : h(
              "ul.session-cards",
              {},
              ...all.map((s) =>
                h(
                  "li",
                  { class: live && Number(live.el.dataset.session) === s.id ? "card active" : "card" },
                  // A session another station runs is watched on that station's server.
                  s.owner && s.owner !== me.server_id
                    ? h("a", { "data-testid": "watch-elsewhere", "data-session": String(s.id), href: s.owner_url ? `${s.owner_url.replace(/\/$/, "")}/supervisor` : "#" }, `Session #${s.id}`)
                    : h("button.link", { "data-testid": "watch-session", "data-session": String(s.id), onclick: () => open(s.id) }, `Session #${s.id}`),
                  h(`span.badge.state-${s.state}`, {}, s.state),
                  h("span.small", {}, ` subject ${s.subject_id} · ${s.config.method} · ${s.config.task} · ${s.config.pace} · ${s.counts.trials_done}/${s.config.n_trials} trials${s.owner ? ` · station ${s.owner}` : ""}`),
                ),
              ),
            ),
      );
    } catch (e) {
      err.textContent = `Cannot list sessions: ${errorText(e)}`;
    }
  };

  root.append(
    h(
      "header.top",
      {},
      h("h1", {}, "SSVEP Reach"),
      h("span.muted", {}, "supervisor view (read-only)"),
      h("span.spacer", {}),
      h("span.badge", { "data-testid": "role" }, `${me.label} · ${me.role}`),
      h("button.secondary", { onclick: logout }, "Sign out"),
    ),
    h("div.supervisor", {}, h("div.panel", {}, h("h3", {}, "Live sessions"), err, listBox), liveBox),
  );
  await refresh();
  window.setInterval(() => void refresh(), 3000);
  const wanted = Number(params.get("session") ?? "");
  if (wanted > 0) open(wanted);
}
