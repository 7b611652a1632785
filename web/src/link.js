// The model kept in the page's address: `#src=` and the text, deflated and in base64url, so that a link
// reproduces what the sender saw. The browser's own CompressionStream, no library.

export const MOST_BYTES = 4_000_000; // pogc's default source-size limit: a hostile link is refused, not unpacked

async function transform(bytes, stream) {
  const reader = new Blob([bytes]).stream().pipeThrough(stream).getReader();
  const chunks = [];
  let size = 0;
  for (;;) {
    const {done, value} = await reader.read();
    if (done) break;
    size += value.length;
    if (size > MOST_BYTES) {
      await reader.cancel();
      throw new RangeError(`the model in the link is larger than ${MOST_BYTES} bytes`);
    }
    chunks.push(value);
  }
  return new Uint8Array(await new Blob(chunks).arrayBuffer());
}

function toBase64Url(bytes) {
  let binary = "";
  for (const byte of bytes) binary += String.fromCharCode(byte);
  return btoa(binary).replaceAll("+", "-").replaceAll("/", "_").replace(/=+$/, "");
}

function fromBase64Url(text) {
  const binary = atob(text.replaceAll("-", "+").replaceAll("_", "/"));
  return Uint8Array.from(binary, (c) => c.charCodeAt(0));
}

export async function encodeModel(text) {
  return `src=${toBase64Url(await transform(new TextEncoder().encode(text), new CompressionStream("deflate-raw")))}`;
}

export async function decodeModel(hash) {
  if (!hash.startsWith("src=")) return null;
  const bytes = await transform(fromBase64Url(hash.slice(4)), new DecompressionStream("deflate-raw"));
  return new TextDecoder("utf-8", {fatal: true}).decode(bytes);
}
