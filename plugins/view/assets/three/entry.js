export * from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
export { ConvexGeometry } from 'three/examples/jsm/geometries/ConvexGeometry.js';
