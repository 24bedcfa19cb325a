// Read a KTX2 file with readers texbake does not use to write it: ktx-parse (container, DFD) and
// three.js's build of the Basis Universal transcoder (ETC1S / UASTC pixels).
// Usage: node ktx2.mjs FILE.ktx2 [OUT.rgba]  -> prints JSON facts; OUT gets level 0 as RGBA8 (Basis only).
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { read } from 'ktx-parse';

const here = path.dirname(fileURLToPath(import.meta.url));
const [file, out] = process.argv.slice(2);
const bytes = new Uint8Array(fs.readFileSync(file));
const ktx = read(bytes);
const dfd = ktx.dataFormatDescriptor[0];
const facts = {
  vkFormat: ktx.vkFormat, width: ktx.pixelWidth, height: ktx.pixelHeight, levels: ktx.levels.length,
  supercompression: ktx.supercompressionScheme, colorModel: dfd.colorModel, transfer: dfd.transferFunction,
  levelBytes: ktx.levels.map((l) => l.levelData.byteLength),
};
if (ktx.vkFormat !== 0) {  // BCn and other GPU formats: the container is all this reader checks
  console.log(JSON.stringify(facts));
  process.exit(0);
}
const dir = path.join(here, 'node_modules/three/examples/jsm/libs/basis/');
const source = fs.readFileSync(dir + 'basis_transcoder.js', 'utf8');
const BASIS = new Function('module', 'exports', 'require', '__dirname', source + '\nreturn BASIS;')(
  {}, {}, createRequire(import.meta.url), dir);
const basis = await BASIS({ wasmBinary: fs.readFileSync(dir + 'basis_transcoder.wasm') });
basis.initializeBasis();
const file2 = new basis.KTX2File(bytes);
if (!file2.isValid() || !file2.startTranscoding()) throw new Error(`${file}: the Basis transcoder rejects it`);
const fmt = basis.transcoder_texture_format.cTFRGBA32.value;
facts.uastc = file2.isUASTC();
facts.hasAlpha = file2.getHasAlpha();
if (out) {
  const pixels = new Uint8Array(file2.getImageTranscodedSizeInBytes(0, 0, 0, fmt));
  if (!file2.transcodeImage(pixels, 0, 0, 0, fmt, 0, -1, -1)) throw new Error(`${file}: transcoding failed`);
  fs.writeFileSync(out, pixels);
}
file2.close();
file2.delete();
console.log(JSON.stringify(facts));
