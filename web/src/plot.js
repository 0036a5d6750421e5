// One figure: a uPlot chart with labelled axes, a live legend (hover or arrow keys read the
// values out), error bars and vertical markers, a link to the JSON it is drawn from and a CSV
// download of its points. The figure element carries what was drawn, read from the chart's own
// data, as data-series / data-points / data-labels.
import uPlot from 'uplot';
import { el, num } from './format.js';
import { colour, dash } from './palette.js';

// spec: {id, title, caption, xLabel, yLabel, xLog, yLog, columns: [x name, y name],
//        sources: [{href, label}], series: [{label, points: [[x, y, lo, hi]], style, colourIndex}],
//        vlines: [{x, label}]}
// style: 'points' (markers), 'line', 'linepoints', 'dashed' (a fitted or reference curve).
export function figure(spec) {
  const root = el('figure', { className: 'plot', id: `plot-${spec.id}`, 'data-plot': spec.id });
  const heading = el('figcaption', {}, el('h3', {}, spec.title));
  root.append(heading);
  const chartBox = el('div', {
    className: 'chart',
    tabIndex: 0,
    role: 'group',
    'aria-label': `${spec.title}. Arrow keys step through the points; the legend reads them out.`,
  });
  root.append(chartBox);
  const notes = [];
  const { data, kept, hidden, xExtent, yExtent } = align(spec);
  if (hidden > 0) notes.push(`${hidden} point${hidden > 1 ? 's' : ''} at or below 0 not shown on the log axis (they are in the CSV).`);
  if (spec.caption) notes.unshift(spec.caption);

  let chart = null;
  if (data[0].length === 0) {
    chartBox.append(el('p', { className: 'empty' }, spec.empty ?? 'No points yet.'));
    chartBox.tabIndex = -1;
  } else {
    chart = draw(spec, kept, data, chartBox, xExtent, yExtent);
  }
  root.append(el('p', { className: 'note' }, notes.join(' ')));
  root.append(links(spec));
  describe(root, chart, kept);
  root.chart = chart; // the uPlot instance, for readers in the console and for tests
  return root;
}

// The aligned columns uPlot takes: the union of x values, and per series its y at each x
// (null where it has none); lo/hi columns for error bars beside each.
function align(spec) {
  let hidden = 0;
  const usable = ([x, y]) => Number.isFinite(x) && Number.isFinite(y) && (!spec.xLog || x > 0) && (!spec.yLog || y > 0);
  const kept = spec.series.map((s, index) => {
    const points = [];
    for (const p of s.points) {
      if (usable(p)) points.push(p);
      else if (Number.isFinite(p[0]) && Number.isFinite(p[1]) && s.style !== 'dashed') hidden++;
    }
    return { ...s, points, colourIndex: s.colourIndex ?? index };
  }).filter((s) => s.points.length > 0);
  const xs = [...new Set(kept.flatMap((s) => s.points.map((p) => p[0])))].sort((a, b) => a - b);
  const at = new Map(xs.map((x, i) => [x, i]));
  const data = [xs];
  for (const s of kept) {
    const y = new Array(xs.length).fill(null);
    const count = new Array(xs.length).fill(0);
    s.lo = new Array(xs.length).fill(null);
    s.hi = new Array(xs.length).fill(null);
    for (const [x, value, lo, hi] of s.points) {
      const i = at.get(x);
      // Several points of one series at one x (several seeds) are drawn as their mean.
      y[i] = count[i] === 0 ? value : (y[i] * count[i] + value) / (count[i] + 1);
      count[i]++;
      if (Number.isFinite(lo) && (!spec.yLog || lo > 0)) s.lo[i] = lo;
      if (Number.isFinite(hi) && (!spec.yLog || hi > 0)) s.hi[i] = hi;
    }
    data.push(y);
  }
  const extent = (values) => values.reduce(([lo, hi], v) => [Math.min(lo, v), Math.max(hi, v)], [Infinity, -Infinity]);
  const xExtent = extent([...xs, ...(spec.vlines ?? []).map((l) => l.x).filter((x) => Number.isFinite(x) && (!spec.xLog || x > 0))]);
  const yExtent = extent(kept.flatMap((s) => [...s.points.map((p) => p[1]), ...s.lo, ...s.hi].filter((v) => v !== null && Number.isFinite(v))));
  return { data, kept, hidden, xExtent, yExtent };
}

// A scale range that holds every point, error bar and marker: whole decades on a log axis, a
// 5% margin on a linear one (uPlot's own range is taken from the y values only, and a single
// point would sit on an edge).
function paddedRange([lo, hi], log) {
  return () => {
    if (!Number.isFinite(lo) || !Number.isFinite(hi)) return log ? [1, 10] : [0, 1];
    // Whole decades on a log axis: uPlot's log ticks start from a power of ten.
    if (log) return hi / lo < 1.01 ? uPlot.rangeLog(lo / 3, hi * 3, 10, true) : uPlot.rangeLog(lo, hi, 10, true);
    if (hi - lo <= 1e-9 * Math.abs(lo)) {
      const d = Math.abs(lo) * 0.1 || 1;
      return [lo - d, hi + d];
    }
    const d = (hi - lo) * 0.05;
    return [lo - d, hi + d];
  };
}

function tickLabels(log) {
  return (u, splits) => splits.map((v) => {
    if (v === null) return '';
    if (!log) return num(v, 3);
    const mantissa = v / 10 ** Math.floor(Math.log10(v) + 1e-9);
    return Math.abs(mantissa - 1) < 1e-6 || Math.abs(mantissa - 3) < 1e-6 ? num(v, 2) : '';
  });
}

function draw(spec, kept, data, box, xExtent, yExtent) {
  const series = [{ label: spec.columns[0], value: (u, v) => num(v) }];
  for (const s of kept) {
    const c = colour(s.colourIndex);
    const markers = s.style === 'points' || s.style === 'linepoints';
    series.push({
      label: s.label,
      stroke: c,
      width: s.style === 'dashed' ? 1.5 : 2,
      dash: s.style === 'dashed' ? [6, 4] : dash(s.colourIndex),
      spanGaps: true,
      paths: s.style === 'points' ? () => null : undefined,
      points: { show: markers, size: 7, fill: c, stroke: c },
      value: (u, v) => num(v),
    });
  }
  const errorBars = (u) => {
    const ctx = u.ctx;
    ctx.save();
    kept.forEach((s, k) => {
      if (!u.series[k + 1].show) return;
      ctx.strokeStyle = colour(s.colourIndex);
      ctx.lineWidth = 1.5 * devicePixelRatio;
      const cap = 4 * devicePixelRatio;
      for (let i = 0; i < data[0].length; i++) {
        if (s.lo[i] === null && s.hi[i] === null) continue;
        const x = u.valToPos(data[0][i], 'x', true);
        const y0 = u.valToPos(s.lo[i] ?? data[k + 1][i], 'y', true);
        const y1 = u.valToPos(s.hi[i] ?? data[k + 1][i], 'y', true);
        ctx.beginPath();
        ctx.moveTo(x, y0);
        ctx.lineTo(x, y1);
        if (s.lo[i] !== null) { ctx.moveTo(x - cap, y0); ctx.lineTo(x + cap, y0); }
        if (s.hi[i] !== null) { ctx.moveTo(x - cap, y1); ctx.lineTo(x + cap, y1); }
        ctx.stroke();
      }
    });
    for (const line of spec.vlines ?? []) {
      if (!Number.isFinite(line.x)) continue;
      const x = u.valToPos(line.x, 'x', true);
      ctx.strokeStyle = '#555';
      ctx.setLineDash([4 * devicePixelRatio, 3 * devicePixelRatio]);
      ctx.lineWidth = devicePixelRatio;
      ctx.beginPath();
      ctx.moveTo(x, u.bbox.top);
      ctx.lineTo(x, u.bbox.top + u.bbox.height);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = '#333';
      ctx.font = `${12 * devicePixelRatio}px sans-serif`;
      // The label on the side of the line with more room.
      const right = x < u.bbox.left + u.bbox.width / 2;
      ctx.textAlign = right ? 'left' : 'right';
      ctx.fillText(line.label, x + (right ? 4 : -4) * devicePixelRatio, u.bbox.top + 14 * devicePixelRatio);
    }
    ctx.restore();
  };
  const width = () => Math.max(280, Math.min(box.clientWidth || 640, 900));
  const options = {
    width: width(),
    height: window.innerWidth < 600 ? 240 : 320,
    scales: {
      x: { time: false, distr: spec.xLog ? 3 : 1, range: paddedRange(xExtent, spec.xLog) },
      y: { distr: spec.yLog ? 3 : 1, range: paddedRange(yExtent, spec.yLog) },
    },
    axes: [
      { label: spec.xLabel, values: tickLabels(spec.xLog), size: 40 },
      { label: spec.yLabel, values: tickLabels(spec.yLog), size: 60 },
    ],
    series,
    legend: { live: true },
    cursor: { focus: { prox: 16 }, points: { size: 9 } },
    hooks: { draw: [errorBars] },
  };
  const chart = new uPlot(options, data, box);
  new ResizeObserver(() => {
    const w = width();
    if (Math.abs(w - chart.width) > 4) chart.setSize({ width: w, height: chart.height });
  }).observe(box);
  box.addEventListener('keydown', (event) => stepCursor(chart, event));
  return chart;
}

// Arrow keys move the read-out cursor from point to point (left/right), Escape hides it.
function stepCursor(chart, event) {
  const xs = chart.data[0];
  const last = xs.length - 1;
  let idx = chart.cursor.idx ?? -1;
  if (event.key === 'ArrowRight') idx = Math.min(last, idx + 1);
  else if (event.key === 'ArrowLeft') idx = idx < 0 ? last : Math.max(0, idx - 1);
  else if (event.key === 'Home') idx = 0;
  else if (event.key === 'End') idx = last;
  else if (event.key === 'Escape') { chart.setCursor({ left: -10, top: -10 }); return; }
  else return;
  event.preventDefault();
  const ys = chart.data.slice(1).map((col) => col[idx]).find((v) => v !== null && v !== undefined);
  chart.setCursor({ left: chart.valToPos(xs[idx], 'x'), top: ys === undefined ? 0 : chart.valToPos(ys, 'y') });
}

function links(spec) {
  const bar = el('p', { className: 'links' });
  for (const source of spec.sources ?? []) {
    bar.append(el('a', { href: source.href, className: 'json', 'data-json': source.href }, source.label ?? 'JSON'), ' ');
  }
  bar.append(el('button', { type: 'button', className: 'csv', onclick: () => downloadCsv(spec) }, 'CSV'));
  return bar;
}

function csvCell(value) {
  if (value === null || value === undefined) return '';
  const text = String(value);
  return /[",\n]/.test(text) ? `"${text.replaceAll('"', '""')}"` : text;
}

export function csvText(spec) {
  const [xName, yName] = spec.columns;
  const rows = [['series', xName, yName, `${yName}_low`, `${yName}_high`]];
  for (const s of spec.series) {
    for (const [x, y, lo, hi] of s.points) rows.push([s.label, x, y, lo ?? null, hi ?? null]);
  }
  return rows.map((r) => r.map(csvCell).join(',')).join('\n') + '\n';
}

function downloadCsv(spec) {
  const url = URL.createObjectURL(new Blob([csvText(spec)], { type: 'text/csv' }));
  const link = el('a', { href: url, download: `${spec.csvName ?? spec.id}.csv` });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

// What the chart holds, for readers and tests: series with at least one point, and points.
function describe(root, chart, kept) {
  let series = 0;
  let points = 0;
  const labels = [];
  if (chart) {
    chart.data.slice(1).forEach((col, k) => {
      const n = col.filter((v) => v !== null && v !== undefined).length;
      if (n > 0 && kept[k].style !== 'dashed') {
        series++;
        labels.push(kept[k].label);
      }
      if (kept[k].style !== 'dashed') points += n;
    });
  }
  root.dataset.series = String(series);
  root.dataset.points = String(points);
  root.dataset.labels = JSON.stringify(labels);
}
