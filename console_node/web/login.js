// The login form: POST /api/login, then the console.
'use strict';
document.getElementById('login').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  const error = document.getElementById('login-error');
  error.textContent = '';
  try {
    const r = await fetch('/api/login', {
      method: 'POST',
      headers: {'Content-Type': 'application/json'},
      body: JSON.stringify({user: document.getElementById('user').value,
                            password: document.getElementById('password').value}),
    });
    if (r.ok) {
      location.href = '/';
      return;
    }
    const body = await r.json().catch(() => ({}));
    error.textContent = body.error || ('login failed (' + r.status + ')');
  } catch (e) {
    error.textContent = 'the console cannot be reached: ' + e;
  }
});
