// MikkTSpace reference tangents for a triangle soup (tests/test_tangents.py).
// usage: node tangents.js POSITIONS NORMALS UVS OUT  (raw little-endian float32 files)
const fs = require("fs");
const { generateTangents } = require("mikktspace");

const read = (path) => {
  const bytes = fs.readFileSync(path);
  return new Float32Array(bytes.buffer, bytes.byteOffset, bytes.byteLength / 4);
};
const [positions, normals, uvs, out] = process.argv.slice(2);
const tangents = generateTangents(read(positions), read(normals), read(uvs));
fs.writeFileSync(out, Buffer.from(tangents.buffer, tangents.byteOffset, tangents.byteLength));
