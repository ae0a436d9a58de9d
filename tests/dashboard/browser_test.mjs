// Browser test of a generated report: loads it from disk in headless Debian
// Chromium (through playwright-core, no network), waits until every chart has
// been drawn, and fails unless
//   - every chart container holds a non-empty SVG (or canvas) with marks,
//   - the number of charts is the number the page declares (>= --min-charts),
//   - the console shows no error and the page threw nothing,
//   - no request left the file:// origin,
//   - an injected sweep name (--expect-text) appears as text only: no <img>
//     elements exist and no dialog opened.
// Saves a full-page screenshot.
//
//   node tests/dashboard/browser_test.mjs REPORT.html SCREENSHOT.png
//        [--min-charts N] [--expect-text TEXT] [--sections DIR]
// --sections DIR also saves one screenshot per <section> (DIR/ID.png).
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const args = process.argv.slice(2);
if (args.length < 2) {
  console.error('usage: browser_test.mjs REPORT.html SCREENSHOT.png [--min-charts N] [--expect-text T]');
  process.exit(2);
}
const [report, screenshot] = args;
const opt = (name) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : undefined;
};
const minCharts = Number(opt('--min-charts') ?? 1);
const expectText = opt('--expect-text');
const sectionsDir = opt('--sections');
const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';

const failures = [];
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'mmrl-chromium-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath,
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  viewport: { width: 1280, height: 900 },
});
try {
  const page = context.pages()[0] ?? (await context.newPage());
  page.on('console', (msg) => {
    if (msg.type() === 'error' || msg.type() === 'warning') {
      failures.push(`console ${msg.type()}: ${msg.text()}`);
    }
  });
  page.on('pageerror', (err) => failures.push(`page error: ${err.message}`));
  page.on('dialog', async (d) => {
    failures.push(`a dialog opened (${d.type()}: ${d.message()}): injected script ran`);
    await d.dismiss();
  });
  page.on('request', (req) => {
    if (!req.url().startsWith('file:') && !req.url().startsWith('data:')) {
      failures.push(`network request: ${req.url()}`);
    }
  });

  await page.goto(pathToFileURL(path.resolve(report)).href, { waitUntil: 'load' });
  await page.waitForFunction(() => document.body.getAttribute('data-charts') === 'done',
                             null, { timeout: 60000 });
  const charts = await page.$$eval('div.chart', (divs) => divs.map((d) => {
    const svg = d.querySelector('svg');
    const canvas = d.querySelector('canvas');
    const box = (svg ?? canvas)?.getBoundingClientRect();
    return {
      id: d.id,
      svg: !!svg,
      canvas: !!canvas,
      width: box ? box.width : 0,
      height: box ? box.height : 0,
      marks: svg ? svg.querySelectorAll('path, rect, line, circle, text').length : 0,
      text: d.textContent.slice(0, 200),
    };
  }));
  if (charts.length < minCharts) failures.push(`only ${charts.length} charts, expected >= ${minCharts}`);
  for (const c of charts) {
    if (!(c.svg || c.canvas) || c.width < 50 || c.height < 50 || (c.svg && c.marks < 5)) {
      failures.push(`chart ${c.id} did not render: ${JSON.stringify(c)}`);
    }
  }
  const specs = await page.$$eval('script[type="application/json"]', (s) => s.length);
  if (specs !== charts.length) failures.push(`${specs} chart specs but ${charts.length} containers`);
  const images = await page.$$eval('img', (imgs) => imgs.length);
  if (images > 0) failures.push(`${images} <img> elements: markup from the database was not escaped`);
  if (expectText !== undefined) {
    const body = await page.evaluate(() => document.body.innerText);
    if (!body.includes(expectText)) failures.push(`the text ${JSON.stringify(expectText)} is not shown`);
  }
  const sections = await page.$$eval('section', (s) => s.map((x) => x.id));
  for (const id of ['scorecard', 'fig2', 'fig3', 'fig4', 'fig7', 'fig8', 'robustness', 'sensitivity']) {
    if (!sections.includes(id)) failures.push(`section ${id} is missing`);
  }
  await page.screenshot({ path: screenshot, fullPage: true });
  if (sectionsDir !== undefined) {
    fs.mkdirSync(sectionsDir, { recursive: true });
    for (const id of sections) {
      await page.locator(`section#${id}`).screenshot({ path: path.join(sectionsDir, `${id}.png`) });
    }
  }
  console.log(`browser: ${charts.length} charts rendered (${charts.map((c) => c.marks).join(' ')} marks), ` +
              `screenshot ${screenshot}`);
} finally {
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
if (failures.length > 0) {
  for (const f of failures) console.error(`FAIL ${f}`);
  process.exit(1);
}
console.log('browser test: 1 passed, 0 failed');
