// The dashboard's entry: the token field, the hash router (#/, #/sweep/ID, #/sweep/ID/job/JID)
// and the polling loop of the page on screen.
import { keepToken, storedToken } from './api.js';
import { el } from './format.js';
import { jobPage } from './job_page.js';
import { sweepListPage } from './sweep_list.js';
import { sweepPage } from './sweep_page.js';

let current = null; // {stop()} of the page on screen

function crumbs(parts) {
  const nav = document.getElementById('crumbs');
  nav.replaceChildren(...parts.flatMap((p, i) => [i ? ' › ' : '', p.href ? el('a', { href: p.href }, p.text) : el('span', { 'aria-current': 'page' }, p.text)]));
}

function route() {
  current?.stop();
  const main = document.getElementById('main');
  const hash = location.hash || '#/';
  let m;
  if ((m = hash.match(/^#\/sweep\/(\d+)\/job\/(\d+)$/))) {
    crumbs([{ text: 'sweeps', href: '#/' }, { text: `sweep ${m[1]}`, href: `#/sweep/${m[1]}` }, { text: `job ${m[2]}` }]);
    current = jobPage(main, Number(m[1]), Number(m[2]));
  } else if ((m = hash.match(/^#\/sweep\/(\d+)$/))) {
    crumbs([{ text: 'sweeps', href: '#/' }, { text: `sweep ${m[1]}` }]);
    current = sweepPage(main, Number(m[1]));
  } else {
    crumbs([{ text: 'sweeps' }]);
    current = sweepListPage(main);
  }
}

function tokenField() {
  const form = document.getElementById('token-form');
  const input = document.getElementById('token');
  const state = document.getElementById('token-state');
  const show = () => { state.textContent = storedToken() ? 'kept for this tab' : 'none'; };
  input.value = storedToken();
  show();
  form.addEventListener('submit', (event) => {
    event.preventDefault();
    keepToken(input.value.trim());
    show();
  });
}

tokenField();
window.addEventListener('hashchange', route);
route();
