// The operator's token: typed once into a login form, kept in sessionStorage (per tab, gone
// when the tab closes), never put in a URL. Windows opened from the console inherit it.
import { Api, ApiError, errorText } from "./api";
import { h } from "./dom";
import type { Me } from "./proto";

const KEY = "reach.token";

export function storedToken(): string | null {
  return sessionStorage.getItem(KEY);
}

export function logout(): void {
  sessionStorage.removeItem(KEY);
  location.reload();
}

export interface Login {
  api: Api;
  token: string;
  me: Me;
}

// Resolves once a token the server accepts is known (stored or typed in).
export async function login(root: HTMLElement, title: string): Promise<Login> {
  const saved = storedToken();
  if (saved) {
    try {
      const api = new Api(saved);
      return { api, token: saved, me: await api.me() };
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 401)) throw e;
      sessionStorage.removeItem(KEY);
    }
  }
  return new Promise((resolve) => {
    const input = h("input", { type: "password", name: "token", autocomplete: "off", placeholder: "rt.…", "data-testid": "token-input" });
    const msg = h("p.error", {});
    const form = h(
      "form.login",
      {
        onsubmit: async (ev: Event) => {
          ev.preventDefault();
          const token = input.value.trim();
          if (!token) return;
          msg.textContent = "";
          try {
            const api = new Api(token);
            const me = await api.me();
            sessionStorage.setItem(KEY, token);
            form.remove();
            resolve({ api, token, me });
          } catch (e) {
            msg.textContent = e instanceof ApiError && e.status === 401 ? "This token is not valid." : errorText(e);
          }
        },
      },
      h("h1", {}, title),
      h("p", {}, "Sign in with your access token (the admin token is printed by ", h("code", {}, "reach serve"), " on its first start)."),
      h("label.field", {}, h("span", {}, "Token"), input),
      h("button", { type: "submit", "data-testid": "login" }, "Sign in"),
      msg,
    );
    root.append(form);
    input.focus();
  });
}
