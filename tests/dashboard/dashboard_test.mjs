// The dashboard in a real browser: Debian's chromium, headless, driven by playwright-core,
// against a real chuted running a small job and a tiny campaign. The page must show the job's
// live state and its profiles while it runs, the campaign's members, fits and figures, agree
// with the API at the end, and log no console error.
//
//   node tests/dashboard/dashboard_test.mjs CHUTED [ARTEFACT_DIR]
//
// Exits 77 (ctest: skipped) with the reason when chromium or playwright-core is missing.
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const [chuted, artefacts = fs.mkdtempSync(path.join(os.tmpdir(), "chute-dashboard-"))] = process.argv.slice(2);
const browserPath = process.env.CHROMIUM || "/usr/bin/chromium";

const daemons = [];  // started below; skip() stops those already running
function skip(reason) {
  console.log(`SKIPPED: ${reason}`);
  for (const d of daemons) d.kill("SIGTERM");
  process.exit(77);
}
function check(cond, what) {
  if (!cond) throw new Error(`FAILED: ${what}`);
  console.log(`ok: ${what}`);
}

if (!chuted || !fs.existsSync(chuted)) throw new Error(`usage: dashboard_test.mjs CHUTED [DIR] (no chuted at ${chuted})`);
if (!fs.existsSync(browserPath)) skip(`no chromium at ${browserPath} (apt-get install chromium, or set $CHROMIUM; scripts/setup.sh does)`);
let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch {
  skip("playwright-core is not installed: npm ci --prefix tests/dashboard (scripts/setup.sh does)");
}

// ---- daemons of our own, on free ports: one open, one that needs a token

const data = fs.mkdtempSync(path.join(os.tmpdir(), "chute-dashboard-data-"));
function startDaemon(name, ...extra) {
  const proc = spawn(chuted, ["--data", path.join(data, name), "--listen", "127.0.0.1:0", "--progress-every", "0.1", ...extra], {
    env: { ...process.env, OMP_WAIT_POLICY: "passive" }, stdio: ["ignore", "pipe", "pipe"],
  });
  daemons.push(proc);
  let log = "";
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`chuted did not start:\n${log}`)), 20000);
    const take = (chunk) => {
      log += chunk;
      const m = log.match(/listening on (http:\/\/127\.0\.0\.1:\d+)/);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    };
    proc.stdout.on("data", take);
    proc.stderr.on("data", take);
    proc.on("exit", (code) => reject(new Error(`chuted exited (${code}):\n${log}`)));
  });
}
const url = await startDaemon("open");

async function api(p, init) {
  const r = await fetch(url + p, init);
  const body = await r.json();
  if (!r.ok) throw new Error(`${p}: ${r.status} ${JSON.stringify(body)}`);
  return body;
}

// steady at t = 3 at the latest, then 50 time units of sampling: about 8 s on one idle core
const spec = {
  seed: 31, geometry: { W: 3, Lx: 6, N: 150 }, material: { kn: 1e4 },
  protocol: { t_start: 1, t_transient_max: 3, t_sample: 50, steady_window: 0.5, steady_tol: 0.9,
              bed_z0_tol: 100, bed_nu_tol: 0.99 },
  numerics: { threads: 1, max_steps: 80000 },
};

// Back to the list: the row of the `kind` (job or campaign) `id` comes to show `field`
// completed, and its link opens that job's or campaign's page.
async function listShowsCompletedAndLinks(page, kind, id, field) {
  await page.click("a.brand");
  await page.waitForFunction(([kind, id, field]) => {
    const td = document.querySelector(`tr[data-${kind}="${id}"] td[data-field="${field}"]`);
    return td && td.textContent === "completed";
  }, [kind, id, field], { timeout: 10000 });
  check(true, `the list shows the ${kind} completed`);
  await page.click(`tr[data-${kind}="${id}"] a`);
  await page.waitForFunction(([kind, id]) => location.hash === `#/${kind}s/${id}`
    && document.getElementById(`${kind}-id`).textContent === id, [kind, id], { timeout: 10000 });
  check(true, `the list's link opens the ${kind}'s page`);
}

let browser;
const problems = []; // console errors and uncaught exceptions of the page
try {
  const root = await fetch(url + "/");
  if (root.status === 503) skip(`chuted was built without its dashboard: ${(await root.json()).error.message}`);
  check(root.status === 200 && root.headers.get("content-type").startsWith("text/html"), "GET / answers the page as HTML");
  check((await fetch(url + "/dashboard/no-such-file")).status === 404, "an unknown dashboard file is 404");

  browser = await chromium.launch({ executablePath: browserPath, args: ["--no-sandbox", "--disable-gpu"] });
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
  page.on("console", (m) => { if (m.type() === "error") problems.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));

  // the job list first; the job is submitted from outside and its page opened from its address
  // at once, while the job runs (the list and its link are checked at the end)
  await page.goto(url + "/");
  await page.waitForSelector("#jobs-view:not([hidden])");
  const job = await api("/v1/jobs", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(spec) });
  const submitted = Date.now();
  await page.goto(`${url}/#/jobs/${job.id}`);
  await page.waitForSelector("#job-view:not([hidden])[data-statuses]", { timeout: 10000 });
  check(await page.textContent("#job-id") === job.id, `the job page names the job (${Date.now() - submitted} ms after its submission)`);
  const first = await page.getAttribute("#job-view", "data-statuses");
  check(first.split(" ").every((s) => s === "queued" || s === "running"),
        `the page opened before the job ended (statuses seen ${first})`);

  // the charts fill while it runs, and the page follows it to its end without a reload
  await page.waitForSelector('[data-chart="vx"][data-points]', { timeout: 60000 });
  const live = await page.$eval("#job-view", (e) => e.dataset.statuses);
  check(live.includes("running"), `the page saw the job running (${live})`);
  await page.waitForFunction(() => document.getElementById("job-status").textContent === "completed"
    && document.getElementById("profiles-note").textContent.startsWith("final"), null, { timeout: 120000 });
  const statuses = await page.$eval("#job-view", (e) => e.dataset.statuses);
  check(/running.*completed/.test(statuses), `the page followed the job to its end through the event stream (${statuses})`);
  const updates = Number(await page.getAttribute("#charts", "data-updates"));
  check(updates >= 2, `the profiles were redrawn while it ran (${updates} times)`);

  // the DOM against the API
  const doc = await api(`/v1/jobs/${job.id}`);
  const prof = await api(`/v1/jobs/${job.id}/profiles`);
  check(await page.textContent("#job-status") === doc.status, `status matches the API (${doc.status})`);
  check(await page.textContent("#job-phase") === (doc.phase || "–"), `phase matches the API (${doc.phase})`);
  for (const name of ["Q_star", "V_max", "z0"]) {
    const s = prof.scalars[name];
    const shown = await page.getAttribute(`tr[data-scalar="${name}"] td.num`, "data-value");
    check(s.value !== null && Number(shown) === s.value, `scalar ${name} shows the API's ${s.value} (${shown})`);
  }
  const slabs = prof.profiles.nu.filter((v) => v !== null).length;
  for (const key of ["nu", "vx", "T", "wy", "Nc"]) {
    const points = Number(await page.getAttribute(`[data-chart="${key}"]`, "data-points"));
    const expected = prof.profiles[key].filter((v) => v !== null).length;
    check(points > 0 && points === expected, `chart ${key} plots the ${expected} slabs with data of the API's profile (${slabs} with ν)`);
  }
  check(await page.$$eval(".chart canvas", (c) => c.length) === 5, "five charts are drawn");

  const shot = path.join(artefacts, "dashboard.png");
  await page.screenshot({ path: shot, fullPage: true });
  console.log(`screenshot: ${shot}`);

  // back to the list: the finished job's row agrees with the API, and links to its page
  await listShowsCompletedAndLinks(page, "job", job.id, "status");

  // a tiny campaign (two seeds of a short run): its page follows it to its end through the
  // campaign's event stream and agrees with the API; the list links to it
  const tiny = {
    seed: 1, geometry: { W: 3, Lx: 6, N: 150 }, material: { kn: 1e4 },
    protocol: { t_start: 1, t_transient_max: 2, t_sample: 1, steady_window: 0.5 },
    numerics: { threads: 1, max_steps: 1500 },
  };
  const camp = await api("/v1/campaigns", { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ name: "dashboard-tiny", base: tiny, axes: { seed: [1, 2] } }) });
  await page.goto(`${url}/#/campaigns/${camp.id}`);
  await page.waitForSelector('#campaign-view:not([hidden])[data-state="completed"]', { timeout: 120000 });
  const refreshes = Number(await page.getAttribute("#campaign-view", "data-refreshes"));
  check(refreshes >= 2, `the campaign page refreshed at its events until completed (${refreshes} times)`);
  const cdoc = await api(`/v1/campaigns/${camp.id}`);
  const cfits = await api(`/v1/campaigns/${camp.id}/fits`);
  check(await page.textContent("#campaign-id") === camp.id, "the campaign page names the campaign");
  check(await page.textContent("#campaign-status") === cdoc.state && cdoc.state === "completed", `state matches the API (${cdoc.state})`);
  check(await page.textContent("#campaign-members-n") === String(cdoc.members) && cdoc.members === 2, "the member count matches the API (2)");
  check(await page.textContent("#campaign-finished") === String(cdoc.finished), `finished matches the API (${cdoc.finished})`);
  for (const [status, jobs] of Object.entries(cdoc.members_by_status)) {
    const shown = await page.$$eval(`#campaign-members li[data-status="${status}"] a`, (as) => as.map((a) => a.textContent));
    check(JSON.stringify(shown.sort()) === JSON.stringify([...jobs].sort()), `members ${status}: the API's ${jobs.length} jobs`);
  }
  const fitRows = cfits.fits.reduce((n, f) => n + (f.ok && f.coefficients.length ? f.coefficients.length : 1), 0);
  check(await page.$$eval("#campaign-fits tbody tr", (r) => r.length) === fitRows, `the fits table has a row per coefficient or unfitted law (${fitRows})`);
  for (const f of cfits.fits.filter((x) => x.ok)) {
    for (const k of f.coefficients.filter((x) => typeof x.value === "number")) {
      const shown = await page.getAttribute(`tr[data-fit="${f.name}"][data-coefficient="${k.name}"] td.num`, "data-value");
      check(Number(shown) === k.value, `fit ${f.name} ${k.name} shows the API's ${k.value}`);
    }
  }
  const figs = await page.$$eval("#campaign-figures figure", (fs) => fs.map((f) => ({
    name: f.dataset.figure, bytes: Number(f.dataset.bytes), w: f.querySelector("img").naturalWidth })));
  for (const fig of figs) {
    const svg = await (await fetch(`${url}/v1/campaigns/${camp.id}/figures/${fig.name}.svg`)).text();
    check(fig.bytes === new Blob([svg]).size && fig.w > 0, `figure ${fig.name}: the API's SVG (${fig.bytes} bytes), drawn ${fig.w} px wide`);
  }
  check(figs.length === 8, "eight figures are shown");
  await page.screenshot({ path: path.join(artefacts, "campaign.png"), fullPage: true });
  await listShowsCompletedAndLinks(page, "campaign", camp.id, "state");
  check(problems.length === 0, `no console errors (${problems.join("; ") || "none"})`);

  // with --token-file the page loads without the token, asks for it, then shows the jobs
  const secret = "a-dashboard-test-token-0123456789";
  fs.writeFileSync(path.join(data, "token"), secret + "\n");
  const locked = await startDaemon("locked", "--token-file", path.join(data, "token"));
  const lockedPage = await browser.newPage();
  const lockedProblems = [];
  lockedPage.on("console", (m) => { if (m.type() === "error") lockedProblems.push(m.text()); });
  lockedPage.on("pageerror", (e) => lockedProblems.push(`page error: ${e.message}`));
  await lockedPage.goto(locked + "/");
  await lockedPage.waitForSelector("#token-form:not([hidden])", { timeout: 10000 });
  check(true, "a server with a token serves the page, which asks for the token");
  await lockedPage.fill("#token", secret);
  await lockedPage.click("#token-form button");
  await lockedPage.waitForFunction(() => document.getElementById("jobs-total").textContent === "0 jobs", null, { timeout: 10000 });
  check(await lockedPage.isHidden("#token-form"), "with the token the page reads the API (0 jobs) and hides the form");
  const unexpected = lockedProblems.filter((t) => !/status of 401/.test(t));
  check(unexpected.length === 0, `no console errors but the 401s before the token (${lockedProblems.length} of those)`);
} finally {
  if (browser) await browser.close();
  for (const d of daemons) {
    if (d.exitCode === null) {
      d.kill("SIGTERM");
      await new Promise((r) => d.once("exit", r));
    }
  }
  fs.rmSync(data, { recursive: true, force: true });
}
