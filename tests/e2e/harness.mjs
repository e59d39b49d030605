// Shared pieces of the browser tests: a real `reach serve` on a free loopback port with a
// temporary database, Debian's Chromium driven by playwright-core (never a downloaded
// browser), console-error capture per page, and screenshots into the build folder.
//   REACH_BIN       the reach binary (CTest passes $<TARGET_FILE:reach>)
//   REACH_WEB_ROOT  the built client (default: the server's compiled-in <build>/web)
//   REACH_E2E_OUT   screenshot folder (default: <tmp>/reach-e2e-screenshots)
//   CHROMIUM        browser binary (default /usr/bin/chromium)
import { spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, rmSync, existsSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { createInterface } from "node:readline";

const require = createRequire(new URL("../../web/package.json", import.meta.url));
const { chromium } = require("playwright-core");

export const OUT = process.env.REACH_E2E_OUT || join(tmpdir(), "reach-e2e-screenshots");
mkdirSync(OUT, { recursive: true });

export async function startServer() {
  const bin = process.env.REACH_BIN;
  if (!bin || !existsSync(bin)) throw new Error(`REACH_BIN must name the reach binary (got ${bin})`);
  const dir = mkdtempSync(join(tmpdir(), "reach-e2e-"));
  const args = ["serve", "--port", "0", "--db", join(dir, "reach.db")];
  if (process.env.REACH_WEB_ROOT) args.push("--web-root", process.env.REACH_WEB_ROOT);
  const env = Object.fromEntries(Object.entries(process.env).filter(([k]) => !k.startsWith("REACH_")));
  const proc = spawn(bin, args, { env, stdio: ["ignore", "pipe", "pipe"] });
  let log = "";
  proc.stderr.on("data", (d) => {
    log += d.toString();
    if (log.length > 200000) log = log.slice(-100000);
  });
  const lines = createInterface({ input: proc.stdout });
  let url = null;
  let admin = null;
  await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`reach serve did not start in 30 s; log:\n${log.slice(-3000)}`)), 30000);
    proc.on("exit", (code) => reject(new Error(`reach serve exited with ${code}; log:\n${log.slice(-3000)}`)));
    lines.on("line", (line) => {
      const m = /^reach: serving on (http:\/\/\S+)/.exec(line);
      if (m) url = m[1].replace(/\/$/, "");
      const a = /^reach: admin token.*?(rt\.\S+)\s*$/.exec(line);
      if (a) admin = a[1];
      if (url && !admin && existsSync(join(dir, "admin.token"))) admin = readFileSync(join(dir, "admin.token"), "utf8").trim();
      if (url && admin) {
        clearTimeout(timer);
        resolve();
      }
    });
  });
  proc.removeAllListeners("exit");
  return {
    url,
    admin,
    dir,
    log: () => log,
    async api(method, path, token, body) {
      const res = await fetch(url + path, {
        method,
        headers: { Authorization: `Bearer ${token}`, ...(body ? { "Content-Type": "application/json" } : {}) },
        body: body ? JSON.stringify(body) : undefined,
      });
      const text = await res.text();
      let json = null;
      try {
        json = JSON.parse(text);
      } catch {
        /* CSV or empty */
      }
      return { status: res.status, json, text, headers: res.headers };
    },
    async stop() {
      if (proc.exitCode === null) {
        proc.kill("SIGTERM");
        await new Promise((r) => {
          const t = setTimeout(() => {
            proc.kill("SIGKILL");
            r();
          }, 20000);
          proc.on("exit", () => {
            clearTimeout(t);
            r();
          });
        });
      }
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

// webgl: the software WebGL flags the 3-D arm needs; they slow every frame, so the flicker
// test goes without.
export async function launchBrowser({ webgl = true } = {}) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    headless: true,
    args: [
      "--no-sandbox",
      "--no-first-run",
      "--disable-quic",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      "--disable-features=Translate,MediaRouter",
      // WebGL for the 3-D arm through the software rasterizer (no GPU on these machines).
      ...(webgl ? ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--ignore-gpu-blocklist"] : []),
    ],
  });
}

// Every console error, uncaught exception and failed request of a page, tagged with its name.
export function watch(page, name, problems) {
  page.on("console", (msg) => {
    if (msg.type() === "error") problems.push(`${name}: console.error: ${msg.text()}`);
  });
  page.on("pageerror", (err) => problems.push(`${name}: uncaught: ${err.message}`));
  page.on("requestfailed", (req) => {
    const f = req.failure()?.errorText ?? "";
    if (f.includes("ERR_ABORTED")) return; // navigations and downloads cancel requests on purpose
    problems.push(`${name}: request failed: ${req.url()} ${f}`);
  });
  page.on("response", (res) => {
    if (res.status() >= 400) problems.push(`${name}: HTTP ${res.status()} ${res.url()}`);
  });
  return page;
}

export async function shot(page, name) {
  const path = join(OUT, `${name}.png`);
  await page.screenshot({ path, fullPage: false });
  return path;
}

export async function signIn(page, token) {
  await page.fill("[data-testid=token-input]", token);
  await page.click("[data-testid=login]");
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
