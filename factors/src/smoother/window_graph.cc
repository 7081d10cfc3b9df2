#include "window_graph.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "vif/core/error.h"

namespace vif::window {

Graph::Graph(bool archive_folded) : archive_folded_(archive_folded) {}

Graph::~Graph() = default;

std::unique_ptr<ceres::Problem> Graph::MakeProblem() {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.enable_fast_removal = true;
  return std::make_unique<ceres::Problem>(po);
}

double* Graph::BlockData(const BlockRef& b) {
  if (b.kind == BlockKind::kFeature) return features.at(b.key)->y.data();
  return const_cast<double*>(NodeBySerial(b.key).x.data());
}

bool Graph::LinearizeAtCurrent(const ceres::CostFunction& cost, const std::vector<BlockRef>& blocks, Eigen::VectorXd* r,
                               std::vector<Eigen::MatrixXd>* J_t) {
  const int rows = cost.num_residuals();
  std::vector<double*> params;
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J_amb;
  std::vector<double*> jac;
  for (size_t k = 0; k < blocks.size(); ++k) {
    params.push_back(BlockData(blocks[k]));
    J_amb.emplace_back(rows, cost.parameter_block_sizes()[k]);
  }
  for (auto& J : J_amb) jac.push_back(J.data());
  r->resize(rows);
  if (!cost.Evaluate(params.data(), r->data(), jac.data())) return false;
  J_t->clear();
  for (size_t k = 0; k < blocks.size(); ++k) {
    if (blocks[k].kind == BlockKind::kNode)
      J_t->push_back(J_amb[k] * PlusJacobian(State::FromAmbient(params[k])));
    else
      J_t->push_back(J_amb[k]);
  }
  return true;
}

std::vector<double*> Graph::BlocksInOrder() const {
  std::vector<double*> blocks;
  for (const auto& n : nodes) blocks.push_back(const_cast<double*>(n->x.data()));
  for (const auto& [key, f] : features) blocks.push_back(const_cast<double*>(f->y.data()));
  return blocks;
}

std::vector<std::unique_ptr<Node>>::const_iterator Graph::FindNode(int64_t serial) const {
  const auto it = std::find_if(nodes.begin(), nodes.end(), [&](const auto& n) { return n->serial == serial; });
  if (it == nodes.end()) throw InternalError("smoother: node " + std::to_string(serial) + " is not in the window");
  return it;
}

const Node& Graph::NodeBySerial(int64_t serial) const { return **FindNode(serial); }

void Graph::AddUniqueBlock(std::vector<BlockRef>* blocks, const BlockRef& b) {
  for (const auto& x : *blocks)
    if (x.kind == b.kind && x.key == b.key) return;
  blocks->push_back(b);
}

int Graph::TangentSize(const BlockRef& b) const {
  return b.kind == BlockKind::kNode ? Tangent::kDim : features.at(b.key)->dim;
}

void Graph::LinearizeRows(const std::vector<size_t>& res_idx, const std::vector<BlockRef>& order, Eigen::MatrixXd* A,
                          Eigen::VectorXd* r) {
  std::vector<int> offset;
  int n = 0;
  for (const auto& b : order) {
    offset.push_back(n);
    n += TangentSize(b);
  }
  std::vector<Eigen::MatrixXd> row_blocks;
  std::vector<Eigen::VectorXd> res_blocks;
  int total_rows = 0;
  for (size_t ri : res_idx) {
    const Residual& res_i = *residuals[ri];
    const int rows = res_i.cost->num_residuals();
    Eigen::VectorXd res;
    std::vector<Eigen::MatrixXd> J_t;
    if (!LinearizeAtCurrent(*res_i.cost, res_i.blocks, &res, &J_t)) continue;
    Eigen::MatrixXd J_all = Eigen::MatrixXd::Zero(rows, n);
    for (size_t k = 0; k < res_i.blocks.size(); ++k) {
      size_t pos = 0;
      while (!(order[pos].kind == res_i.blocks[k].kind && order[pos].key == res_i.blocks[k].key)) ++pos;
      J_all.middleCols(offset[pos], J_t[k].cols()) = J_t[k];
    }
    if (res_i.loss) {
      // IRLS weight of the robust loss at the current residual.
      double rho[3];
      res_i.loss->Evaluate(res.squaredNorm(), rho);
      const double w = std::sqrt(std::max(rho[1], 0.0));
      J_all *= w;
      res *= w;
    }
    row_blocks.push_back(std::move(J_all));
    res_blocks.push_back(std::move(res));
    total_rows += rows;
  }
  A->resize(total_rows, n);
  r->resize(total_rows);
  for (size_t i = 0, row = 0; i < row_blocks.size(); row += row_blocks[i].rows(), ++i) {
    A->middleRows(row, row_blocks[i].rows()) = row_blocks[i];
    r->segment(row, res_blocks[i].size()) = res_blocks[i];
  }
}

void Graph::RemoveResiduals(const std::vector<size_t>& indices, bool archive) {
  std::vector<bool> fold(residuals.size(), false);
  for (size_t ri : indices) fold[ri] = true;
  std::vector<std::unique_ptr<Residual>> kept;
  for (size_t i = 0; i < residuals.size(); ++i) {
    if (!fold[i]) {
      kept.push_back(std::move(residuals[i]));
      continue;
    }
    problem->RemoveResidualBlock(residuals[i]->id);
    // The batch keeps every original factor for its final solve.
    if (archive && archive_folded_ && !residuals[i]->summary) archived_residuals.push_back(std::move(residuals[i]));
  }
  residuals = std::move(kept);
}

void Graph::AddResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                        std::vector<BlockRef> blocks) {
  auto r = std::make_unique<Residual>();
  std::vector<double*> ptrs;
  for (const auto& b : blocks) ptrs.push_back(BlockData(b));
  r->id = problem->AddResidualBlock(cost.get(), loss.get(), ptrs);
  r->cost = std::move(cost);
  r->loss = std::move(loss);
  r->blocks = std::move(blocks);
  residuals.push_back(std::move(r));
}

void Graph::RemoveNode(int64_t serial) {
  for (auto& [key, f] : features) f->observed_by.erase(serial);
  const auto it = FindNode(serial);
  problem->RemoveParameterBlock((*it)->x.data());
  if (archive_folded_) archived_nodes.push_back(std::move(nodes[static_cast<size_t>(it - nodes.cbegin())]));
  nodes.erase(it);
}

void Graph::RemoveFeature(int64_t key) {
  Feature& f = *features.at(key);
  problem->RemoveParameterBlock(f.y.data());
  live_keys.erase(f.id);
  if (archive_folded_) archived_features[key] = std::move(features.at(key));
  features.erase(key);
}

}  // namespace vif::window
