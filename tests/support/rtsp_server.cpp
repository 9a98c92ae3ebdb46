// panoptes_test_rtsp: a real RTSP server for the capture tests, on Debian's
// gst-rtsp-server. It serves a video file (decoded once with OpenCV, kept in
// memory, looped) as H.264 (x264enc) at the file's frame rate, bound to
// 127.0.0.1 only. Prints "port N" on stdout once it listens.
//
//   panoptes_test_rtsp --file F [--port N] [--path /stream] [--fps R]
//                      [--frozen | --no-media] [--user U --password P]
//   panoptes_test_rtsp --silent [--port N]
//
//   --port N     TCP port (0, the default: any free one, printed)
//   --frozen     serve the file's first frame over and over
//   --no-media   answer RTSP (DESCRIBE, SETUP, PLAY) but send no frame after the
//                one the server needs to describe the stream (its caps)
//   --user/--password  basic authentication (gst_rtsp_auth); others get 401
//   --silent     no RTSP at all: accept TCP connections and never answer
//
// A test only: it listens on loopback and sends to loopback.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <glib-unix.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <gst/rtsp-server/rtsp-server.h>
#include <opencv2/videoio.hpp>

namespace {

struct Options {
  std::string file;
  int port = 0;
  std::string path = "/stream";
  double fps = 0;
  bool frozen = false;
  bool no_media = false;
  bool silent = false;
  std::string user, password;
};

struct Clip {
  std::vector<cv::Mat> frames;  // BGR
  double fps = 15;
  bool frozen = false;
  bool no_media = false;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "panoptes_test_rtsp: %s\n", why);
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value after " + a).c_str());
      return argv[++i];
    };
    if (a == "--file") o.file = value();
    else if (a == "--port") o.port = std::atoi(value().c_str());
    else if (a == "--path") o.path = value();
    else if (a == "--fps") o.fps = std::atof(value().c_str());
    else if (a == "--frozen") o.frozen = true;
    else if (a == "--silent") o.silent = true;
    else if (a == "--no-media") o.no_media = true;
    else if (a == "--user") o.user = value();
    else if (a == "--password") o.password = value();
    else usage(("unknown option " + a).c_str());
  }
  if (!o.silent && o.file.empty()) usage("--file is required (or --silent)");
  if (o.user.empty() != o.password.empty()) usage("--user and --password go together");
  if (o.path.empty() || o.path[0] != '/') usage("--path must start with /");
  return o;
}

// Accepts on 127.0.0.1 and holds every connection open without a byte.
int runSilent(const Options& o) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) usage("socket failed");
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(o.port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || listen(fd, 16) != 0) usage("bind failed");
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  std::printf("port %d\n", ntohs(addr.sin_port));
  std::fflush(stdout);
  std::vector<int> held;
  for (;;) {
    const int c = accept(fd, nullptr, nullptr);
    if (c >= 0) held.push_back(c);  // never read, never written, never closed
  }
}

Clip loadClip(const Options& o) {
  Clip clip;
  cv::VideoCapture cap(o.file);
  if (!cap.isOpened()) usage(("cannot open " + o.file).c_str());
  clip.fps = o.fps > 0 ? o.fps : cap.get(cv::CAP_PROP_FPS);
  if (!(clip.fps > 0)) clip.fps = 15;
  cv::Mat f;
  while (clip.frames.size() < 600 && cap.read(f) && !f.empty()) {
    clip.frames.push_back(f.clone());
    if (o.frozen) break;
  }
  if (clip.frames.empty()) usage(("no frames in " + o.file).c_str());
  clip.frozen = o.frozen;
  clip.no_media = o.no_media;
  return clip;
}

struct Feed {
  const Clip* clip = nullptr;
  std::uint64_t index = 0;
};

void needData(GstElement* appsrc, guint, gpointer user) {
  auto* feed = static_cast<Feed*>(user);
  const Clip& clip = *feed->clip;
  // The first frame gives the pipeline its caps, which DESCRIBE needs (without
  // it the server never answers); then the session stays up and nothing comes.
  if (clip.no_media && feed->index >= 1) return;
  const cv::Mat& f = clip.frames[clip.frozen ? 0 : feed->index % clip.frames.size()];
  const gsize size = f.total() * f.elemSize();
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, size, nullptr);
  gst_buffer_fill(buf, 0, f.data, size);
  const GstClockTime duration = static_cast<GstClockTime>(GST_SECOND / clip.fps);
  GST_BUFFER_PTS(buf) = feed->index * duration;
  GST_BUFFER_DURATION(buf) = duration;
  ++feed->index;
  GstFlowReturn ret;
  g_signal_emit_by_name(appsrc, "push-buffer", buf, &ret);
  gst_buffer_unref(buf);
}

// Each new media (one per client, the factory is not shared) gets its own
// feed from frame 0.
void mediaConfigure(GstRTSPMediaFactory*, GstRTSPMedia* media, gpointer user) {
  const Clip& clip = *static_cast<const Clip*>(user);
  GstElement* element = gst_rtsp_media_get_element(media);
  GstElement* appsrc = gst_bin_get_by_name_recurse_up(GST_BIN(element), "src");
  const cv::Mat& f = clip.frames[0];
  const int fps_num = static_cast<int>(clip.fps * 1000 + 0.5);
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "BGR", "width", G_TYPE_INT, f.cols,
                                      "height", G_TYPE_INT, f.rows, "framerate", GST_TYPE_FRACTION, fps_num, 1000,
                                      nullptr);
  g_object_set(G_OBJECT(appsrc), "caps", caps, "format", GST_FORMAT_TIME, nullptr);
  gst_caps_unref(caps);
  auto* feed = new Feed{&clip, 0};
  g_object_set_data_full(G_OBJECT(media), "panoptes-feed", feed, [](gpointer p) { delete static_cast<Feed*>(p); });
  g_signal_connect(appsrc, "need-data", G_CALLBACK(needData), feed);
  gst_object_unref(appsrc);
  gst_object_unref(element);
}

GMainLoop* g_loop = nullptr;

gboolean onSignal(gpointer) {
  g_main_loop_quit(g_loop);
  return G_SOURCE_REMOVE;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  if (o.silent) return runSilent(o);
  const Clip clip = loadClip(o);
  gst_init(&argc, &argv);
  g_loop = g_main_loop_new(nullptr, FALSE);

  GstRTSPServer* server = gst_rtsp_server_new();
  gst_rtsp_server_set_address(server, "127.0.0.1");  // loopback only, never 0.0.0.0
  gst_rtsp_server_set_service(server, std::to_string(o.port).c_str());

  GstRTSPMediaFactory* factory = gst_rtsp_media_factory_new();
  const int key_int = std::max(1, static_cast<int>(clip.fps));
  const std::string launch =
      "( appsrc name=src is-live=true do-timestamp=false ! videoconvert ! video/x-raw,format=I420 ! "
      "x264enc tune=zerolatency speed-preset=ultrafast key-int-max=" + std::to_string(key_int) +
      " ! rtph264pay name=pay0 pt=96 config-interval=1 )";
  gst_rtsp_media_factory_set_launch(factory, launch.c_str());
  gst_rtsp_media_factory_set_shared(factory, FALSE);
  // RTP and RTCP over the RTSP connection or UDP, both on loopback.
  GstRTSPAddressPool* pool = gst_rtsp_address_pool_new();
  gst_rtsp_address_pool_add_range(pool, "127.0.0.1", "127.0.0.1", 40000, 49999, 0);
  gst_rtsp_media_factory_set_address_pool(factory, pool);
  g_object_unref(pool);
  g_signal_connect(factory, "media-configure", G_CALLBACK(mediaConfigure), const_cast<Clip*>(&clip));

  if (!o.user.empty()) {
    GstRTSPAuth* auth = gst_rtsp_auth_new();
    gchar* basic = gst_rtsp_auth_make_basic(o.user.c_str(), o.password.c_str());
    GstRTSPToken* token =
        gst_rtsp_token_new(GST_RTSP_TOKEN_MEDIA_FACTORY_ROLE, G_TYPE_STRING, "user", nullptr);
    gst_rtsp_auth_add_basic(auth, basic, token);
    g_free(basic);
    gst_rtsp_token_unref(token);
    gst_rtsp_server_set_auth(server, auth);
    g_object_unref(auth);
    gst_rtsp_media_factory_add_role(factory, "user", GST_RTSP_PERM_MEDIA_FACTORY_ACCESS, G_TYPE_BOOLEAN, TRUE,
                                    GST_RTSP_PERM_MEDIA_FACTORY_CONSTRUCT, G_TYPE_BOOLEAN, TRUE, nullptr);
  }

  GstRTSPMountPoints* mounts = gst_rtsp_server_get_mount_points(server);
  gst_rtsp_mount_points_add_factory(mounts, o.path.c_str(), factory);
  g_object_unref(mounts);

  if (gst_rtsp_server_attach(server, nullptr) == 0) usage("cannot listen (port in use?)");
  std::printf("port %d\n", gst_rtsp_server_get_bound_port(server));
  std::fflush(stdout);
  g_unix_signal_add(SIGINT, onSignal, nullptr);
  g_unix_signal_add(SIGTERM, onSignal, nullptr);
  g_main_loop_run(g_loop);
  g_object_unref(server);
  g_main_loop_unref(g_loop);
  return 0;
}
