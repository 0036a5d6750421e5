// Repeats a refresh every few seconds while the page is on screen; stop() ends it.
export function poll(refresh, periodMs) {
  let timer = null;
  let stopped = false;
  const tick = async () => {
    let again = true;
    try {
      again = (await refresh()) !== false;
    } finally {
      if (!stopped && again) timer = setTimeout(tick, periodMs);
    }
  };
  tick();
  return { stop() { stopped = true; clearTimeout(timer); } };
}
