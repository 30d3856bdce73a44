// Text for the page, shared by its modules: an element holding text, and distances and clock times as a
// dispatcher reads them.

export function el(tag, content, cls) {
  const e = document.createElement(tag);
  if (content !== undefined) e.textContent = content;
  if (cls) e.className = cls;
  return e;
}

export const km = (m) => `${(m / 1000).toFixed(2)} km`;
export const clock = (iso) => new Date(iso).toLocaleTimeString([], { hour12: false });
