// Loads a lightmapped .usda (a solve's scene.usda) with three.js's USDLoader under Node
// and prints, as JSON on stdout, what a viewer would use:
//   {"meshes": [{"name", "vertices", "uvs", "uvs1", "emissiveMap", "emissiveChannel", "map"}, ...],
//    "prims": [{"path", "points", "displayColors", "displayColorInterpolation"}, ...]}
// "vertices", "uvs" and "uvs1" are the position, uv (primvars:st) and uv1 (primvars:st1)
// attribute counts (three.js de-indexes), "emissiveChannel" the UV set the emissive map reads,
// "emissiveMap"/"map" the URL three.js asked its image loader for (null: no texture),
// resolved against the .usda's directory. Image loading is stubbed (Node has no DOM): the
// URL is recorded, not fetched. "prims" comes from three.js's USDA parser: each Mesh
// prim's point count and primvars:displayColor value count and interpolation.
// Exits 1 (message on stderr) when the file cannot be read or parsed, or holds no mesh.
//
// Usage: node check_lightmaps.mjs FILE.usda
import { readFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { ImageLoader } from 'three';
import { USDLoader } from 'three/addons/loaders/USDLoader.js';
import { USDAParser } from 'three/addons/loaders/usd/USDAParser.js';

function fail(message) {
	process.stderr.write(`check_lightmaps: ${message}\n`);
	process.exit(1);
}

const file = process.argv[2];
if (!file) fail('usage: node check_lightmaps.mjs FILE.usda');

let text;
try {
	text = readFileSync(file, 'utf8');
} catch (e) {
	fail(`${file}: ${e.message}`);
}

ImageLoader.prototype.load = function (url, onLoad) {
	const image = { src: url, width: 1, height: 1 };
	if (onLoad) onLoad(image);
	return image;
};

let group;
try {
	group = new USDLoader().parse(text, dirname(resolve(file)) + '/');
} catch (e) {
	fail(`${file}: USDLoader failed: ${e.stack || e}`);
}

const textureUrl = (texture) => (texture && texture.image ? texture.image.src : null);
const meshes = [];
group.traverse((object) => {
	if (!object.isMesh) return;
	const position = object.geometry.getAttribute('position');
	const uv = object.geometry.getAttribute('uv');
	const uv1 = object.geometry.getAttribute('uv1');
	const material = Array.isArray(object.material) ? object.material[0] : object.material;
	meshes.push({
		name: object.name,
		vertices: position ? position.count : 0,
		uvs: uv ? uv.count : null,
		uvs1: uv1 ? uv1.count : null,
		emissiveMap: material ? textureUrl(material.emissiveMap) : null,
		emissiveChannel: material && material.emissiveMap ? material.emissiveMap.channel : null,
		map: material ? textureUrl(material.map) : null,
	});
});
if (meshes.length === 0) fail(`${file}: USDLoader found no mesh`);

let specs;
try {
	specs = new USDAParser().parseData(text).specsByPath;
} catch (e) {
	fail(`${file}: USDAParser failed: ${e.stack || e}`);
}
const prims = [];
for (const path in specs) {
	if (specs[path].fields.typeName !== 'Mesh') continue;
	const points = specs[path + '.points'];
	const colors = specs[path + '.primvars:displayColor'];
	prims.push({
		path,
		points: points && points.fields.default ? points.fields.default.length / 3 : 0,
		displayColors: colors && colors.fields.default ? colors.fields.default.length / 3 : 0,
		displayColorInterpolation: colors ? colors.fields.interpolation ?? null : null,
	});
}
process.stdout.write(JSON.stringify({ meshes, prims }) + '\n');
