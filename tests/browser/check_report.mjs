// Browser check of the HTML report written by `dhis report`: Debian's Chromium, driven headless by
// playwright-core, loads report.html and checks what a reader would see. Every <img> decoded, every
// inline <svg> laid out with a non-zero box, no console error, page error or failed request, and a
// full-page screenshot that is not blank. The rendered width of each figure is printed as information.
//
// usage: node check_report.mjs [--serve] REPORT_HTML SCREENSHOT_PNG
//   --serve  load the page from a static server on 127.0.0.1 instead of file://
// exit: 0 all checks hold; 1 a check failed (one "FAIL:" line each); 2 usage, launch or load error.

import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import { pathToFileURL } from "node:url";

import { chromium } from "playwright-core";
import { PNG } from "pngjs";

const CHROMIUM = "/usr/bin/chromium";
const CHROMIUM_ARGS = [
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  // Without these Chromium keeps calling Google's hosts, which the CI network refuses.
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
];
const VIEWPORT = { width: 1280, height: 900 };
// The screenshot is blank unless more than this fraction of its pixels differ from the background...
const MIN_NON_BACKGROUND = 0.01;
// ...and it has more than this many distinct colours (a page of text alone has hundreds).
const MIN_COLOURS = 16;
// A channel difference up to this counts as the background (JPEG-free, but antialiasing of edges).
const BACKGROUND_TOLERANCE = 8;
const TIMEOUT_MS = 60_000;

function usage(message) {
  if (message) console.error(`check_report: ${message}`);
  console.error("usage: node check_report.mjs [--serve] REPORT_HTML SCREENSHOT_PNG");
  process.exit(2);
}

function parseArgs(argv) {
  const positional = [];
  let serve = false;
  for (const arg of argv) {
    if (arg === "--serve") serve = true;
    else if (arg === "-h" || arg === "--help") usage();
    else if (arg.startsWith("--")) usage(`unknown option ${arg}`);
    else positional.push(arg);
  }
  if (positional.length !== 2) usage("expected the report's path and the screenshot's path");
  const [report, screenshot] = positional.map((p) => path.resolve(p));
  if (!fs.existsSync(report) || !fs.statSync(report).isFile()) usage(`${report}: no such file`);
  return { report, screenshot, serve };
}

// A static server for the report's folder, on 127.0.0.1 only, on a port the system picks.
function serveFolder(root) {
  const types = {
    ".html": "text/html; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".css": "text/css",
    ".js": "text/javascript",
    ".md": "text/plain; charset=utf-8",
  };
  const server = http.createServer((req, res) => {
    const rel = decodeURIComponent(new URL(req.url, "http://127.0.0.1").pathname);
    const file = path.join(root, path.normalize(rel));
    if (!file.startsWith(root + path.sep) || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
      res.writeHead(404).end();
      return;
    }
    res.writeHead(200, { "content-type": types[path.extname(file)] ?? "application/octet-stream" });
    fs.createReadStream(file).pipe(res);
  });
  return new Promise((resolve, reject) => {
    server.once("error", reject);
    server.listen(0, "127.0.0.1", () => resolve(server));
  });
}

function short(s, n = 60) {
  return s.length > n ? `${s.slice(0, n)}…` : s;
}

function parseCssColour(css) {
  const m = /rgba?\(\s*([\d.]+)[ ,]+([\d.]+)[ ,]+([\d.]+)(?:[ ,/]+([\d.]+))?\s*\)/.exec(css ?? "");
  if (!m) return null;
  const alpha = m[4] === undefined ? 1 : Number(m[4]);
  if (alpha === 0) return null; // transparent: the canvas behind it shows
  return [Number(m[1]), Number(m[2]), Number(m[3])];
}

// Fraction of pixels that differ from the background, and the number of distinct colours.
function analyseScreenshot(buffer, background) {
  const png = PNG.sync.read(buffer);
  const { width, height, data } = png;
  const colours = new Set();
  let differing = 0;
  for (let i = 0; i < data.length; i += 4) {
    const r = data[i];
    const g = data[i + 1];
    const b = data[i + 2];
    colours.add((r << 16) | (g << 8) | b);
    if (
      Math.abs(r - background[0]) > BACKGROUND_TOLERANCE ||
      Math.abs(g - background[1]) > BACKGROUND_TOLERANCE ||
      Math.abs(b - background[2]) > BACKGROUND_TOLERANCE
    ) {
      differing++;
    }
  }
  return { width, height, fraction: differing / (width * height), colours: colours.size };
}

// What runs in the page: the state of every image, inline SVG and figure.
function inspectPage() {
  const describe = (el) => {
    const title = el.querySelector?.("title")?.textContent;
    const text = el.querySelector?.("text")?.textContent;
    return (el.getAttribute("alt") || title || text || "").trim().replace(/\s+/g, " ");
  };
  const images = [...document.images].map((img) => ({
    src: img.currentSrc || img.getAttribute("src") || "",
    alt: img.getAttribute("alt") || "",
    complete: img.complete,
    naturalWidth: img.naturalWidth,
    naturalHeight: img.naturalHeight,
  }));
  // Outermost inline SVGs only: an <svg> nested inside another is part of that figure.
  const svgs = [...document.querySelectorAll("svg")]
    .filter((svg) => !svg.parentElement?.closest("svg"))
    .map((svg) => {
      const box = svg.getBoundingClientRect();
      let content = { width: 0, height: 0 };
      try {
        const b = svg.getBBox();
        content = { width: b.width, height: b.height };
      } catch {
        // getBBox throws on an SVG that is not rendered: leave the zero box.
      }
      return { label: describe(svg), width: box.width, height: box.height, content };
    });
  const figures = [...document.querySelectorAll("figure")].map((fig, index) => {
    const el = fig.querySelector("svg, img") ?? fig;
    const box = el.getBoundingClientRect();
    let intrinsic = null;
    if (el.tagName.toLowerCase() === "img") {
      intrinsic = el.naturalWidth || null;
    } else if (el.tagName.toLowerCase() === "svg") {
      intrinsic = el.viewBox?.baseVal?.width || Number(el.getAttribute("width")) || null;
    }
    return {
      index: index + 1,
      kind: el.tagName.toLowerCase(),
      label: describe(el) || describe(fig),
      width: box.width,
      height: box.height,
      intrinsic,
    };
  });
  const bg = (el) => (el ? getComputedStyle(el).backgroundColor : null);
  return {
    images,
    svgs,
    figures,
    background: [bg(document.body), bg(document.documentElement)],
    scrollWidth: document.documentElement.scrollWidth,
  };
}

async function main() {
  const { report, screenshot, serve } = parseArgs(process.argv.slice(2));
  if (!fs.existsSync(CHROMIUM)) {
    console.error(`check_report: ${CHROMIUM} is missing (apt-get install -y --no-install-recommends chromium)`);
    process.exit(2);
  }

  const failures = [];
  const consoleErrors = [];
  const pageErrors = [];
  const failedRequests = [];
  let consoleWarnings = 0;

  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "dhis-chromium-"));
  let server = null;
  let context = null;
  const cleanup = async () => {
    if (context) await context.close().catch(() => {});
    if (server) server.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  };

  let url;
  try {
    if (serve) {
      server = await serveFolder(path.dirname(report));
      url = `http://127.0.0.1:${server.address().port}/${encodeURIComponent(path.basename(report))}`;
    } else {
      url = pathToFileURL(report).href;
    }
    context = await chromium.launchPersistentContext(userDataDir, {
      executablePath: CHROMIUM,
      headless: true,
      args: CHROMIUM_ARGS,
      viewport: VIEWPORT,
      deviceScaleFactor: 1,
      timeout: TIMEOUT_MS,
    });
  } catch (err) {
    console.error(`check_report: cannot launch ${CHROMIUM}: ${err.message.split("\n")[0]}`);
    await cleanup();
    process.exit(2);
  }

  const page = context.pages()[0] ?? (await context.newPage());
  page.setDefaultTimeout(TIMEOUT_MS);
  page.on("console", (msg) => {
    if (msg.type() === "error") {
      const where = msg.location()?.url ? ` (${short(msg.location().url, 40)})` : "";
      consoleErrors.push(`${msg.text()}${where}`);
    } else if (msg.type() === "warning") {
      consoleWarnings++;
    }
  });
  page.on("pageerror", (err) => pageErrors.push(err.message.split("\n")[0]));
  page.on("requestfailed", (req) => {
    failedRequests.push(`${short(req.url())}: ${req.failure()?.errorText ?? "failed"}`);
  });
  page.on("response", (res) => {
    if (res.status() >= 400) failedRequests.push(`${short(res.url())}: HTTP ${res.status()}`);
  });
  // The report is self-contained: anything that is not the report itself (its folder when served)
  // or a data: URI is refused at once rather than left to time out on the closed network.
  const allowed = serve ? new URL(url).origin : "file://";
  await page.route("**/*", (route) => {
    const target = route.request().url();
    if (target.startsWith(allowed) || target.startsWith("data:")) return route.continue();
    return route.abort("blockedbyclient");
  });

  try {
    const response = await page.goto(url, { waitUntil: "load" });
    if (response && !response.ok()) throw new Error(`HTTP ${response.status()}`);
    // Let every image finish decoding (a broken one rejects; it is counted below).
    await page.evaluate(() =>
      Promise.all([...document.images].map((img) => img.decode().catch(() => {}))),
    );
    await page.evaluate(() => document.fonts.ready);
  } catch (err) {
    console.error(`check_report: cannot load ${url}: ${err.message.split("\n")[0]}`);
    await cleanup();
    process.exit(2);
  }

  const state = await page.evaluate(inspectPage);

  for (const img of state.images) {
    if (!(img.complete && img.naturalWidth > 0)) {
      const status = img.complete ? "broken (naturalWidth 0)" : "not loaded";
      failures.push(`img ${status}: alt="${short(img.alt, 50)}" src=${short(img.src, 48)}`);
    }
  }
  for (const [i, svg] of state.svgs.entries()) {
    const name = `svg #${i + 1} "${short(svg.label, 50)}"`;
    if (!(svg.width > 0 && svg.height > 0)) {
      failures.push(`${name}: empty bounding box ${svg.width}x${svg.height}`);
    } else if (!(svg.content.width > 0 && svg.content.height > 0)) {
      failures.push(`${name}: no rendered content (getBBox ${svg.content.width}x${svg.content.height})`);
    }
  }
  if (state.images.length + state.svgs.length === 0) failures.push("the page has no <img> and no <svg>");

  let shot;
  try {
    await page.screenshot({ path: screenshot, fullPage: true });
    const background = parseCssColour(state.background[0]) ?? parseCssColour(state.background[1]) ?? [255, 255, 255];
    shot = analyseScreenshot(fs.readFileSync(screenshot), background);
    shot.background = background;
  } catch (err) {
    console.error(`check_report: cannot take or read the screenshot: ${err.message.split("\n")[0]}`);
    await cleanup();
    process.exit(2);
  }
  if (!(shot.fraction > MIN_NON_BACKGROUND)) {
    failures.push(
      `screenshot is blank: ${(100 * shot.fraction).toFixed(2)} % of pixels differ from the background ` +
        `rgb(${shot.background.join(",")}), need > ${100 * MIN_NON_BACKGROUND} %`,
    );
  }
  if (!(shot.colours > MIN_COLOURS)) {
    failures.push(`screenshot is blank: ${shot.colours} distinct colours, need > ${MIN_COLOURS}`);
  }
  if (state.scrollWidth > VIEWPORT.width) {
    // Information only: a figure wider than the window makes the page scroll sideways.
    console.log(`note: the page is ${state.scrollWidth} px wide, wider than the ${VIEWPORT.width} px window`);
  }

  for (const msg of consoleErrors) failures.push(`console error: ${short(msg, 160)}`);
  for (const msg of pageErrors) failures.push(`page error: ${short(msg, 160)}`);
  for (const msg of failedRequests) failures.push(`request failed: ${msg}`);

  // The user agent string reads 156.0.0.0; the DevTools protocol has the full version.
  const product = await context
    .newCDPSession(page)
    .then((cdp) => cdp.send("Browser.getVersion"))
    .then((v) => v.product)
    .catch(() => "");
  const version = /\/([\d.]+)/.exec(product)?.[1] ?? "?";
  await cleanup();

  // Information: the rendered size of each figure, and its scale against its drawn size.
  for (const fig of state.figures) {
    const scale = fig.intrinsic ? ` (drawn ${fig.intrinsic} px wide, scale ${(fig.width / fig.intrinsic).toFixed(3)})` : "";
    console.log(
      `figure ${String(fig.index).padStart(2)} ${fig.kind.padEnd(3)} ${fig.width.toFixed(1)}x${fig.height.toFixed(1)} CSS px${scale}: ${short(fig.label, 60)}`,
    );
  }
  for (const failure of failures) console.log(`FAIL: ${failure}`);

  const decoded = state.images.filter((img) => img.complete && img.naturalWidth > 0).length;
  console.log(
    `browser check (Chromium ${version}, ${serve ? "served on 127.0.0.1" : "file://"}): ` +
      `${decoded}/${state.images.length} images decoded, ${state.svgs.length} svgs, ` +
      `${consoleErrors.length} console errors, ${consoleWarnings} console warnings, ` +
      `${pageErrors.length} page errors, ${failedRequests.length} failed requests, ` +
      `screenshot ${shot.width}x${shot.height} ${(100 * shot.fraction).toFixed(1)} % non-background, ` +
      `${shot.colours} colours -> ${failures.length === 0 ? "ok" : `${failures.length} failed`}`,
  );
  process.exit(failures.length === 0 ? 0 : 1);
}

main().catch((err) => {
  console.error(`check_report: ${err.stack ?? err}`);
  process.exit(2);
});
