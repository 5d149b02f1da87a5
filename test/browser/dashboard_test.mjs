// The dashboard in a real browser (Debian's headless Chromium, driven by playwright-core):
// a daemon on a temporary socket runs a short hover job; `quadcrl dashboard` serves it on a
// free port; the page must show the job's row and a curve whose points grow, a wrong token
// and a cross-origin POST must be refused (403), the best policy's flight must draw, and the
// cancel button must cancel the job (the daemon's status says so).
//   node dashboard_test.mjs BIN_DIR WEB_DIR
// QUADCRL_DASHBOARD_SCREENSHOT=FILE also saves a screenshot of the page there (README's).
// Prints one line per check and "N passed, N failed"; the exit code is 0 only if all passed.
import { spawn, execFileSync } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { createInterface } from "node:readline";

const [binDir, webDir] = process.argv.slice(2).map((p) => resolve(p));
const { chromium } = createRequire(join(webDir, "package.json"))("playwright-core");
const quadcrl = join(binDir, "quadcrl");
const dir = mkdtempSync(join(tmpdir(), "quadcrl-dashboard-"));
const socket = join(dir, "quadcrld.sock");
const children = [];
let passed = 0, failed = 0;

function check(name, ok, detail = "") {
  ok ? passed++ : failed++;
  console.log(`${ok ? "ok" : "FAILED"}: ${name}${detail ? ` (${detail})` : ""}`);
}

function start(program, args) {
  const child = spawn(program, args, { stdio: ["ignore", "pipe", "inherit"] });
  children.push(child);
  return child;
}

function status(job) {
  return JSON.parse(execFileSync(quadcrl, ["status", job, "--socket", socket, "--json"])).job;
}

// The first line a child prints that matches, within a deadline (the test's only timing
// bound: a hung program fails the test instead of hanging it).
function lineMatching(child, pattern, seconds) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no line matching ${pattern} within ${seconds} s`)), seconds * 1000);
    createInterface({ input: child.stdout }).on("line", (line) => {
      const m = line.match(pattern);
      if (m) { clearTimeout(timer); resolve(m); }
    });
  });
}

async function until(what, predicate, seconds = 30) {
  for (const end = Date.now() + seconds * 1000; Date.now() < end; await new Promise((r) => setTimeout(r, 100)))
    if (await predicate()) return true;
  throw new Error(`${what}: not within ${seconds} s`);
}

async function run() {
  start(join(binDir, "quadcrld"), ["--socket", socket, "--state-dir", join(dir, "state"), "--max-workers", "2"]);
  await until("quadcrld's socket", () => { try { execFileSync(quadcrl, ["list", "--socket", socket]); return true; } catch { return false; } }, 20);
  // A hover MLP with small batches: an update every few tenths of a second, an evaluation
  // (best.qcrl) every second update; the budget is large, the test cancels it.
  execFileSync(quadcrl, ["submit", "--socket", socket, "--task", "hover", "--policy", "mlp", "--batch-steps", "2000",
    "--max-steps", "100000000", "--seconds", "5", "--eval-every", "2", "--eval-episodes", "1", "--workers", "1"]);
  const dashboard = start(quadcrl, ["dashboard", "--socket", socket, "--port", "0"]);
  const [url, origin, token] = await lineMatching(dashboard, /(http:\/\/127\.0\.0\.1:\d+)\/\?token=([0-9a-f]+)/, 20);

  const wrong = await fetch(`${origin}/api/jobs?token=${"0".repeat(token.length)}`);
  check("a wrong token is refused", wrong.status === 403, `HTTP ${wrong.status}`);
  const missing = await fetch(`${origin}/`);
  check("no token is refused", missing.status === 403, `HTTP ${missing.status}`);
  const crossOrigin = await fetch(`${origin}/api/jobs/job-1/cancel?token=${token}`, { method: "POST", headers: { Origin: "http://evil.example" } });
  check("a cross-origin POST is refused", crossOrigin.status === 403, `HTTP ${crossOrigin.status}`);
  check("the cross-origin POST cancelled nothing", status("job-1").state === "running");

  const browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync"],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
    const errors = [];
    page.on("pageerror", (e) => errors.push(e.message));
    await page.goto(url);
    await page.waitForSelector('#jobs tr[data-job="job-1"]', { timeout: 20000 });
    check("the job's row appears", true);
    await page.click('#jobs tr[data-job="job-1"]');
    const points = () => page.$eval("#chart-mean_return", (f) => Number(f.dataset.points));
    await until("a curve with points", async () => (await points()) >= 2);
    const first = await points();
    await until("the curve grows", async () => (await points()) > first);
    check("a curve with points appears and grows", true, `${first} → ${await points()} points`);
    await until("an evaluation", async () => (await page.$eval("#chart-eval_return", (f) => Number(f.dataset.points))) >= 1);
    check("the evaluation curve has points", true);
    await page.click("#fly");
    await page.waitForFunction(() => Number(document.querySelector("#flight-xt").dataset.points) > 10, null, { timeout: 30000 });
    check("the best policy's flight is drawn", true);
    if (process.env.QUADCRL_DASHBOARD_SCREENSHOT) await page.screenshot({ path: process.env.QUADCRL_DASHBOARD_SCREENSHOT, fullPage: true });
    await page.click("#cancel");
    await until("the job cancelled", () => status("job-1").state === "cancelled");
    check("the cancel button cancels the job", true);
    await page.waitForFunction(() => document.querySelector("#job-state").textContent === "cancelled", null, { timeout: 20000 });
    check("the page shows it cancelled", true);
    check("the page raised no error", errors.length === 0, errors.join("; "));
  } finally {
    await browser.close();
  }
}

try {
  await run();
} catch (e) {
  check("the test ran to its end", false, e.message);
} finally {
  for (const child of children.reverse()) child.kill("SIGTERM");
  await Promise.all(children.map((c) => (c.exitCode !== null ? null : new Promise((r) => c.on("exit", r)))));
  rmSync(dir, { recursive: true, force: true });
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
