// The dashboard's only way to the server: same-origin JSON requests to the /v1 API, and the
// API token kept in this tab's sessionStorage (sent as a Bearer token, only on mutations).

const k_token_key = 'jamflow.token';

export class ApiError extends Error {
  constructor(status, message, field) {
    super(message);
    this.status = status;
    this.field = field ?? null;
  }
}

export function storedToken() {
  return sessionStorage.getItem(k_token_key) ?? '';
}

export function keepToken(token) {
  if (token) sessionStorage.setItem(k_token_key, token);
  else sessionStorage.removeItem(k_token_key);
}

async function request(method, path, withToken) {
  const headers = { Accept: 'application/json' };
  const token = storedToken();
  if (withToken && token) headers.Authorization = `Bearer ${token}`;
  let response;
  try {
    response = await fetch(path, { method, headers, cache: 'no-store', credentials: 'same-origin' });
  } catch (e) {
    throw new ApiError(0, `the server did not answer ${method} ${path}: ${e.message}`);
  }
  const body = await response.json().catch(() => null);
  if (!response.ok) {
    throw new ApiError(response.status, body?.error ?? `${method} ${path} answered ${response.status}`, body?.field);
  }
  return body;
}

export const getJson = (path) => request('GET', path, false);
export const cancelSweep = (id) => request('DELETE', `/v1/sweeps/${encodeURIComponent(id)}`, true);
