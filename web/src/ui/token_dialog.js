// A modal dialog asking for the server's API token. Resolves to the token, or null when
// cancelled ("" is a valid answer only when clearing is allowed).

import { h } from './dom.js';

export function askForToken(reason, allowEmpty = false) {
  return new Promise((resolve) => {
    const input = h('input', { type: 'password', id: 'token-input', autocomplete: 'off', spellcheck: 'false', required: !allowEmpty });
    const form = h('form', { method: 'dialog', className: 'token-form' },
      h('h2', {}, 'API token'),
      h('p', {}, reason),
      h('label', { htmlFor: 'token-input' }, 'Token'),
      input,
      h('p', { className: 'hint' }, 'Stored in this browser (localStorage) and sent as a Bearer token.'),
      h('div', { className: 'actions' },
        h('button', { type: 'button', className: 'secondary', value: 'cancel', onclick: () => finish(null) }, 'Cancel'),
        h('button', { type: 'submit', value: 'ok' }, 'Save')));
    const dialog = h('dialog', { className: 'token-dialog', 'aria-labelledby': 'token-title' }, form);
    form.querySelector('h2').id = 'token-title';
    let done = false;
    const finish = (value) => {
      if (done) return;
      done = true;
      dialog.close();
      dialog.remove();
      resolve(value);
    };
    form.addEventListener('submit', (e) => {
      e.preventDefault();
      const v = input.value.trim();
      if (!v && !allowEmpty) return;
      finish(v);
    });
    dialog.addEventListener('cancel', (e) => {
      e.preventDefault();
      finish(null);
    });
    document.body.append(dialog);
    dialog.showModal();
    input.focus();
  });
}
