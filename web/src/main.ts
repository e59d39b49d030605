// Entry point: one bundle, three pages chosen by the path (the server serves index.html for
// these extension-less routes).
import "./style.css";
import { consolePage } from "./console/shell";
import { stimulusPage } from "./stimulus";
import { supervisorPage } from "./supervisor";

const root = document.getElementById("app");
if (!root) throw new Error("#app missing");
const path = location.pathname.replace(/\/+$/, "");
const page = path === "/stimulus" ? stimulusPage : path === "/supervisor" ? supervisorPage : consolePage;
document.title = path === "/stimulus" ? "SSVEP Reach — stimulus" : path === "/supervisor" ? "SSVEP Reach — supervisor" : "SSVEP Reach — console";
page(root).catch((e: unknown) => {
  const p = document.createElement("p");
  p.className = "error";
  p.textContent = `Could not start: ${e instanceof Error ? e.message : String(e)}`;
  root.append(p);
});
